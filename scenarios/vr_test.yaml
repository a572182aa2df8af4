# The simulated user of the VR side's rostest (sessions/vr_test.yaml, tests/ros/vr_node.test):
# it looks at the spot where the test scene's front wall (scenes/test.yaml) will stand in the
# room and keeps looking while the test's scripted joystick walks the avatar up to it, then
# reaches, pushes, lets go. This fixed user does not follow the VR side (the virtual user does, tests/ros/gym_walk.test): the
# touch is placed where the walk puts the wall (the avatar blocked 0.3 m before it, the station
# at x = 1.15 m: the wall at x = 0.85 m in the room, yaw 0, no redirection needed).
name: vr_test
start: {x_m: 1.35, y_m: 0.05, yaw_deg: 180}   # facing the robot (-x)
actions:
  # The eyes go to the spot at once and stay there while the avatar walks (looking straight ahead
  # instead, the gaze would name the wall at head height as soon as it is within reach).
  - look: {at: [0.85, 0.05, 1.25], duration_s: 0.6}                        # 0
  - stand: {duration_s: 3.9}                                               # 1: the avatar walks
  - reach: {to: [0.85, 0.05, 1.25], palm_normal: [-1, 0, 0], duration_s: 1.0}  # 2
  - push: {force_N: [[0.0, 0.0], [0.4, 20.0], [1.2, 20.0]], max_travel_m: 0.10} # 3
  - hold: {duration_s: 0.3}                                                # 4
  - release: {distance_m: 0.15, duration_s: 0.5}                           # 5
  - lower: {duration_s: 0.7}                                               # 6
  - stand: {duration_s: 1.0}                                               # 7
