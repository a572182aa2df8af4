# Low gains and slow limits for the first runs on a real arm (robot.launch first_run:=true,
# docs/real_robot.md). Loaded on top of controller.yaml: only these keys change. Every value is
# inside its field's range and the whole passes the controller's validation
# (tests/python/test_robot_launch.py). None of it was run on hardware: it is the cautious end of
# each range, to be raised step by step toward controller.yaml once the arm behaves.

# Impedance: a quarter of the approach and hold stiffness. A door spring must stay below
# hold_stiffness_N_per_m / 19 (the series stiffness rule of controller.yaml), hence the door's.
approach_stiffness_N_per_m: 1500.0
approach_rot_stiffness_Nm_per_rad: 100.0
hold_stiffness_N_per_m: 5000.0
hold_rot_stiffness_Nm_per_rad: 100.0
door_max_stiffness_N_per_m: 250.0

# The board's path: 5 cm/s and 0.1 rad/s instead of 1 m/s and 1.5 rad/s.
motion:
  speed_mps: 0.05
  accel_mps2: 0.25
  jerk_mps3: 2.5
  yaw_rate_rad_s: 0.1
  yaw_accel_rad_s2: 0.5
  yaw_jerk_rad_s3: 5.0
ssm_decel_mps2: 0.125               # the speed limit near the hand plans with half of accel_mps2

# Joint speeds: the path slows at 20 % of a joint's limit, the brake acts from 30 %, SAFE_STOP at 50 %.
reference_joint_speed_fraction: 0.2
joint_speed_brake_fraction: 0.3
velocity_limit_fraction: 0.5

# Torques and forces: commands clamped at half the effort limits (gravity included), the board
# yields from 40 N on (the integral's 30 N stays below it). Gravity alone takes 22 % of A2's
# limit at the home pose and 35 % with the arm stretched out horizontally (the rig's URDF,
# RobotModel.gravity_torques), so half the limit leaves the law room.
torque_limit_fraction: 0.5
force_limit_N: 40.0
