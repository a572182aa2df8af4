# The simulated user of the short session (sessions/short.yaml, tests/ros/session.test):
# one touch of a reachable wall with a 20 N push, a pause (the rostest sends its bad
# targets then), one reach for a wall beyond the arm's reach (the hand meets air).
name: session_short
start: {x_m: 2.0, y_m: 0.05, yaw_deg: 180}   # facing the robot (-x)
actions:
  - stand: {duration_s: 0.3}                                               # 0
  - walk: {to: [1.35, 0.05], speed_mps: 1.0}                               # 1
  # The reachable touch: a wall ahead (yaw 0) at chest height. The user looks at the spot,
  # fixates it for a moment, then reaches.
  - look: {at: [0.85, 0.05, 1.25], duration_s: 0.6}                        # 2
  - stand: {duration_s: 0.4}                                               # 3
  - reach: {to: [0.85, 0.05, 1.25], palm_normal: [-1, 0, 0], duration_s: 1.0}  # 4
  - push: {force_N: [[0.0, 0.0], [0.4, 20.0], [1.2, 20.0]], max_travel_m: 0.10} # 5
  - hold: {duration_s: 0.3}                                                # 6
  - release: {distance_m: 0.15, duration_s: 0.5}                           # 7
  - lower: {duration_s: 0.7}                                               # 8
  - stand: {duration_s: 1.5}                                               # 9
  # The unreachable touch: 1.05 m ahead of the robot, to the left of the board.
  - walk: {to: [1.55, -0.20], speed_mps: 0.8}                              # 10
  - look: {at: [1.05, -0.20, 1.25], duration_s: 0.4}                       # 11
  - reach: {to: [1.05, -0.20, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.8} # 12
  - push: {force_N: [[0.0, 0.0], [0.3, 10.0], [0.8, 10.0]], max_travel_m: 0.10} # 13
  - release: {distance_m: 0.15, duration_s: 0.5}                           # 14
  - lower: {duration_s: 0.6}                                               # 15
  - stand: {duration_s: 0.5}                                               # 16
