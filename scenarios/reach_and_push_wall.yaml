# The user walks up to a virtual wall in front of the robot, looks at it, reaches for it
# with the right hand (palm facing the robot, -x), pushes with a rising then steady force,
# holds, lets go and lowers the hand. Where the hand lands depends on where the board is:
# with no board there, the hand meets empty air and stops at the push's travel limit.
name: reach_and_push_wall
body: {height_m: 1.75}
palm: {stiffness_N_per_m: 600, damping_Ns_per_m: 40}
start: {x_m: 2.6, y_m: 0.0, yaw_deg: 180}  # facing the robot (-x)
actions:
  - stand: {duration_s: 0.5}
  - walk: {to: [1.35, 0.0], speed_mps: 1.0}
  - look: {at: [0.85, 0.1, 1.25], duration_s: 0.4}
  - reach: {to: [0.85, 0.1, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.7}
  - push: {force_N: [[0.0, 0.0], [0.4, 15.0], [1.5, 15.0]], max_travel_m: 0.10}
  - hold: {duration_s: 0.5}
  - release: {distance_m: 0.15, duration_s: 0.5}
  - lower: {duration_s: 0.8}
  - stand: {duration_s: 0.5}
