# The user walks to a virtual revolving door, reaches for it and pushes it open through a
# 30 degree swing about its hinge (a vertical axis 0.35 m to the user's left of the hand),
# pressing 12 N on it the whole way (ramped in over the first 0.3 s); then lets go and lowers
# the hand. The door is what resists: against a fixed board the hand's spring winds up.
name: push_door
start: {x_m: 2.4, y_m: 0.3, yaw_deg: 180}
actions:
  - stand: {duration_s: 0.5}
  - walk: {to: [1.35, 0.0], speed_mps: 1.2}
  - look: {at: [0.85, 0.1, 1.2], duration_s: 0.4}
  - reach: {to: [0.85, 0.1, 1.2], palm_normal: [-1, 0, 0], duration_s: 0.8}
  # Hinge at y = -0.25 (the user faces -x, so that is to the left): +30 deg about +z turns the
  # hand side of the door away from the user, toward -x.
  - push_door: {hinge: [0.85, -0.25], sweep_deg: 30, force_N: 12.0, duration_s: 2.0}
  - release: {distance_m: 0.15, duration_s: 0.5}
  - lower: {duration_s: 0.8}
