# Parameters of hwall_sim_node (launch_ros1/sim.launch, session.launch). Units in the names.
# THE REALISTIC RIG: series-elastic joints, an FRI-like command link, a torque rate limit, the
# KUKA safety monitoring and the brakes are on (docs/simulator.md gives each number's source
# or says it was chosen). launch_ros1/config/sim_ideal.yaml is the same robot with every
# realism part off (the rigid, instant rig of before); the benchmarks print both.
# The rig's keys are the fields of hwall::sim::RigWorldConfig (cpp/sim/include/hwall/sim/
# rig_world_fields.hpp: name, range, meaning); the benchmarks and the closed-loop harness load
# this same file (bench/bench_rig.hpp), so their figures describe this rig. Unknown keys are
# refused; urdf_path comes from the launch file.
time_step_s: 0.001          # physics step and publishing period (sim time)
real_time_factor: 1.0       # 1 = locked to real time; 5 = five times faster; 0 = as fast as possible
# Initial configuration (rad, iiwa_joint_1..7): the authors' home pose (0, 30, 0, -90, 0, -30, 0) deg.
q0_rad: [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]
joint_damping_Nm_s_rad: [0.5, 0.5, 0.5, 0.5, 0.3, 0.2, 0.2]   # viscous, tau = -d qdot
joint_coulomb_friction_Nm: [0.3, 0.3, 0.2, 0.2, 0.1, 0.05, 0.05]
command_timeout_s: 0.005    # the robot holds a command at most this long, then brakes (FRI: a
                            # torque command at least every 5 ms, shared/reference/iiwa7_r800.md)
torque_sensor:
  noise_sigma_Nm: 0.05      # white noise of each reading
  resolution_Nm: 0.01       # quantisation step (0 = none)
  bias_Nm: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
# Model error: the simulated links differ from the URDF the controller uses.
random_link_mass_error: 0.0 # e.g. 0.1 for +-10 % on every link's mass (drawn from seed)
# link_mass_scale: {iiwa_link_4: 1.1, board_link: 0.95}
seed: 1
self_collision: true
room: true                  # floor (z = 0) and four walls: collide, and the camera sees them
# --- Realism (docs/simulator.md, "Realism"): each part switchable. ---
elastic_joints:
  enabled: true
  # Joint spring and damper between motor and link; the torque sensor reads the spring.
  # No published identification of the iiwa 7's joint stiffness was found: chosen, of the
  # order of the DLR/KUKA LWR family's (docs/simulator.md).
  stiffness_Nm_rad: [10000.0, 10000.0, 6000.0, 6000.0, 4000.0, 2000.0, 2000.0]
  damping_Nm_s_rad: [11.0, 11.0, 7.0, 7.0, 5.7, 2.4, 2.4]     # about 10 % of critical (chosen)
  # Rotor inertia reflected through the gear (ratio 160): 1.3 kg m^2 for the big drives
  # (a 5.2e-5 kg m^2 rotor x 160^2), scaled with the drives' torque (chosen).
  motor_inertia_kg_m2: [1.3, 1.3, 0.8, 0.8, 0.8, 0.3, 0.3]
  torque_feedback_gain: 3.0   # the robot's torque controller: the motors look 4 times lighter
  reported_position: motor    # the iiwa measures joint position on the motor side
command_link:
  enabled: true
  delay_min_s: 0.001          # each command arrives 1 to 2 ms after it was sent (jitter)
  delay_max_s: 0.002
  loss_probability: 0.001     # one packet in a thousand lost (chosen: no published figure)
# The drives' torque rate limit: the full effort range in 10 ms (chosen: no published figure).
torque_rate_limit_Nm_s: [17600.0, 17600.0, 11000.0, 11000.0, 11000.0, 4000.0, 4000.0]
safety:
  enabled: true
  # Joint torque monitoring: 85 % of the data sheet's maximum torques (176, 110, 40 N m).
  joint_torque_limit_Nm: [150.0, 150.0, 95.0, 95.0, 95.0, 34.0, 34.0]
  # Cartesian velocity monitoring of elbow, flange, tool and board: 1.5 m/s (above the
  # demo's 1.27 m/s peak, about a human reach's peak speed: docs/simulator.md).
  cartesian_speed_limit_mps: 1.5
  stop_category: 1            # STOP 1: the drives brake the arm to rest, then the brakes engage
brakes: true                  # held on the brakes until the first valid command
# The simulated Kinect (enabled by the launch file's camera:=true).
camera:
  rate_hz: 30.0
  noise: true
  seed: 1
  # Pose: looking from eye_m at target_m (world frame, m); leave out for the default Kinect
  # pose (behind and beside the robot, 1.9 m up, watching the user area through the board).
  # eye_m: [-0.8, 0.7, 1.9]
  # target_m: [1.3, 0.0, 1.1]
  # Mounting error, in the camera's optical frame (m; a rotation vector, rad): the camera
  # renders from the pose above times this error while tf carries the pose above, as a taped
  # pose would be off; `hwall calibrate camera` finds it (docs/tracking.md, "Camera
  # calibration"). Zero: none. The launch files' camera_pose_error_m / _rad override these.
  pose_error_m: [0.0, 0.0, 0.0]
  pose_error_rad: [0.0, 0.0, 0.0]
tf_period_s: 0.01           # the rig's links on /tf every 10 ms of sim time (0: off)
# clock_period_s: 0.001     # /clock at most this often (default: every step)
publish_user_truth: true    # /hwall/user from the simulated user's TRUTH (until the tracker exists)
# duration_s: 0             # stop after this much sim time (0: run until shut down)
