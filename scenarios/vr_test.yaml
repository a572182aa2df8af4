# The simulated user of the VR side's rostest (sessions/vr_test.yaml, tests/ros/vr_node.test):
# it stands while the test's scripted joystick walks the avatar up to the test scene's front
# wall (scenes/test.yaml), then looks at the spot where that wall now stands in the room,
# reaches, pushes, lets go. The user does not follow the VR side yet (issue 14 part 6): the
# touch is placed where the walk puts the wall (the avatar blocked 0.3 m before it, the station
# at x = 1.15 m: the wall at x = 0.85 m in the room, yaw 0, no redirection needed).
name: vr_test
start: {x_m: 1.35, y_m: 0.05, yaw_deg: 180}   # facing the robot (-x)
actions:
  - stand: {duration_s: 3.5}                                               # 0: the avatar walks
  - look: {at: [0.85, 0.05, 1.25], duration_s: 0.6}                        # 1
  - stand: {duration_s: 0.4}                                               # 2
  - reach: {to: [0.85, 0.05, 1.25], palm_normal: [-1, 0, 0], duration_s: 1.0}  # 3
  - push: {force_N: [[0.0, 0.0], [0.4, 20.0], [1.2, 20.0]], max_travel_m: 0.10} # 4
  - hold: {duration_s: 0.3}                                                # 5
  - release: {distance_m: 0.15, duration_s: 0.5}                           # 6
  - lower: {duration_s: 0.7}                                               # 7
  - stand: {duration_s: 1.0}                                               # 8
