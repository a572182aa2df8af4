# The simulated user of the demo session (sessions/demo.yaml, which numbers these actions
# from 0 to say when each virtual wall or door is active). World frame: the robot at the
# origin facing +x, the user area along +x. Four touches of reachable walls turned 0, -30,
# 0 and +30 deg with pushes of 5, 15, 25 and 40 N (consecutive walls differ by 30 deg at
# most: the board turns between them), one reach for a wall the arm cannot reach (the hand
# meets air), then a revolving door pushed open and walked through. Each touch: the user
# looks at the spot (0.6 s), fixates it (0.3 s), reaches (1.0 s, the slow end of a human
# reach), pushes, holds, lets go and lowers the hand.
name: session_demo
start: {x_m: 2.4, y_m: 0.1, yaw_deg: 180}   # facing the robot (-x)
actions:
  - stand: {duration_s: 0.5}                                                   # 0
  - walk: {to: [1.35, 0.1], speed_mps: 1.0}                                    # 1
  # Touch 1: a wall ahead (yaw 0) at chest height, a light 5 N push.
  - look: {at: [0.85, 0.10, 1.25], duration_s: 0.6}                            # 2
  - stand: {duration_s: 0.3}                                                   # 3
  - reach: {to: [0.85, 0.10, 1.25], palm_normal: [-1, 0, 0], duration_s: 1.0}  # 4
  - push: {force_N: [[0.0, 0.0], [0.3, 5.0], [1.2, 5.0]], max_travel_m: 0.10}  # 5
  - hold: {duration_s: 0.3}                                                    # 6
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 7
  - lower: {duration_s: 0.7}                                                   # 8
  # Touch 2: a wall turned -30 deg (normal (cos -30, sin -30, 0)) to the left; the user
  # walks in front of it and faces it; 15 N.
  - walk: {to: [1.23, -0.40], speed_mps: 0.8}                                  # 9
  - turn: {yaw_deg: 150, duration_s: 0.6}                                      # 10
  - look: {at: [0.80, -0.15, 1.20], duration_s: 0.6}                           # 11
  - stand: {duration_s: 0.3}                                                   # 12
  - reach: {to: [0.80, -0.15, 1.20], palm_normal: [-0.8660254, 0.5, 0], duration_s: 1.0}  # 13
  - push: {force_N: [[0.0, 0.0], [0.4, 15.0], [1.4, 15.0]], max_travel_m: 0.10}  # 14
  - hold: {duration_s: 0.3}                                                    # 15
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 16
  - lower: {duration_s: 0.7}                                                   # 17
  # Touch 3: the wall ahead again (yaw 0), low and a little to the left, 25 N.
  - turn: {yaw_deg: 180, duration_s: 0.6}                                      # 18
  - walk: {to: [1.30, -0.05], speed_mps: 0.8}                                  # 19
  - look: {at: [0.80, -0.05, 1.05], duration_s: 0.6}                           # 20
  - stand: {duration_s: 0.3}                                                   # 21
  - reach: {to: [0.80, -0.05, 1.05], palm_normal: [-1, 0, 0], duration_s: 1.0} # 22
  - push: {force_N: [[0.0, 0.0], [0.5, 25.0], [1.5, 25.0]], max_travel_m: 0.10}  # 23
  - hold: {duration_s: 0.3}                                                    # 24
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 25
  - lower: {duration_s: 0.7}                                                   # 26
  # Touch 4: a wall turned +30 deg to the right, high, the hardest push: 40 N.
  - walk: {to: [1.28, 0.50], speed_mps: 0.8}                                   # 27
  - turn: {yaw_deg: 210, duration_s: 0.6}                                      # 28
  - look: {at: [0.85, 0.25, 1.40], duration_s: 0.6}                            # 29
  - stand: {duration_s: 0.3}                                                   # 30
  - reach: {to: [0.85, 0.25, 1.40], palm_normal: [-0.8660254, -0.5, 0], duration_s: 1.0}  # 31
  - push: {force_N: [[0.0, 0.0], [0.6, 40.0], [1.6, 40.0]], max_travel_m: 0.10}  # 32
  - hold: {duration_s: 0.3}                                                    # 33
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 34
  - lower: {duration_s: 0.7}                                                   # 35
  # Touch 5: a wall 1.05 m ahead of the robot, beyond the arm's reach with the board facing
  # the user: the board stays where it is and the hand meets air (stops at max_travel_m).
  - turn: {yaw_deg: 180, duration_s: 0.6}                                      # 36
  - walk: {to: [1.55, -0.20], speed_mps: 0.8}                                  # 37
  - look: {at: [1.05, -0.20, 1.25], duration_s: 0.6}                           # 38
  - stand: {duration_s: 0.3}                                                   # 39
  - reach: {to: [1.05, -0.20, 1.25], palm_normal: [-1, 0, 0], duration_s: 1.0} # 40
  - push: {force_N: [[0.0, 0.0], [0.3, 10.0], [1.0, 10.0]], max_travel_m: 0.10}  # 41
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 42
  - lower: {duration_s: 0.7}                                                   # 43
  # The revolving door: closed in the plane x = 0.85, hinge at y = -0.25 (the user's left),
  # leaf 0.8 m wide toward +y. The user pushes it open by 20 deg about +z in 3 s (the hand
  # side swings away, toward -x), walks into the opening with the hand still on the door,
  # lets go.
  - walk: {to: [1.35, 0.10], speed_mps: 0.8}                                   # 44
  - look: {at: [0.85, 0.10, 1.20], duration_s: 0.6}                            # 45
  - stand: {duration_s: 0.3}                                                   # 46
  - reach: {to: [0.85, 0.10, 1.20], palm_normal: [-1, 0, 0], duration_s: 1.0}  # 47
  - push_door: {hinge: [0.85, -0.25], sweep_deg: 20, force_N: 12.0, duration_s: 3.0}  # 48
  - walk: {to: [1.00, 0.20], speed_mps: 0.5}                                   # 49
  - release: {distance_m: 0.15, duration_s: 0.5}                               # 50
  - lower: {duration_s: 0.7}                                                   # 51
  - stand: {duration_s: 1.0}                                                   # 52
