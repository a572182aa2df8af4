# THE IDEAL RIG: launch_ros1/config/sim.yaml's robot, room, friction and sensor noise with
# every realism part off (rigid joints, an instant command link, no torque rate limit, no
# safety monitoring, no brakes): the rig every figure described before issue 11. The
# benchmarks print its figures beside the realistic rig's; tests/cpp/
# test_rig_world_ideal_golden.cpp holds it to a recording of the RigWorld of before.
# Parameters of hwall_sim_node (launch_ros1/sim.launch, session.launch). Units in the names.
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
command_timeout_s: 0.01     # a command older than this (sim time) is stale: zero torque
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
# --- Realism: all off (sim.yaml has them on, with their sources). ---
elastic_joints:
  enabled: false
command_link:
  enabled: false
torque_rate_limit_Nm_s: []   # none (explicit, so that this file read over sim.yaml is ideal too)
safety:
  enabled: false
brakes: false
# The simulated Kinect (enabled by the launch file's camera:=true).
camera:
  rate_hz: 30.0
  noise: true
  seed: 1
  # Pose: looking from eye_m at target_m (world frame, m); leave out for the default Kinect
  # pose (behind and beside the robot, 1.9 m up, watching the user area through the board).
  # eye_m: [-0.8, 0.7, 1.9]
  # target_m: [1.3, 0.0, 1.1]
tf_period_s: 0.01           # the rig's links on /tf every 10 ms of sim time (0: off)
# clock_period_s: 0.001     # /clock at most this often (default: every step)
# duration_s: 0             # stop after this much sim time (0: run until shut down)
