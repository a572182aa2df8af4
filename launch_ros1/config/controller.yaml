# Parameters of hwall_controller_node (launch_ros1/session.launch): every field of
# hwall::control::ControllerConfig (cpp/core/include/hwall/control/controller_config.hpp,
# whose visitFields lists each with its valid range), units in the names. A field left out keeps the header's default; the values below are
# those defaults unless a comment says otherwise. Bad values, and keys that are no parameter,
# stop the node at start with a message naming the parameter.
# urdf_path and map_path (required) come from the launch file's args.
status_rate_hz: 100.0               # /hwall/status at most this often (state time)

# What the command carries (docs/real_robot.md). 1 on the real iiwa in FRI torque mode, which
# adds its own gravity compensation (with the load data set on the cabinet): the command then
# excludes g(q). 0 for the simulator, which applies the command as it is. robot.launch sets 1.
robot_compensates_gravity: 0
# 1: a dry run: everything is computed (status, map lookups, modes), the command is only g(q)
# (ZERO with robot_compensates_gravity): the board does not move. robot.launch dry_run:=true.
dry_run: 0

tick_s: 0.001                       # the robot's state period: one update per state message (1 kHz)
max_period_s: 0.002                 # longer measured periods are a gap: bounded step, observer restarts
late_period_s: 0.0015               # status timing counts periods above this ...
update_work_budget_s: 0.0005        # ... and update() work above this (the node measures it)
# The state stream's time base: a state not within max_state_gap_s after the last accepted one
# (a repeat, one from the past or the far future) is skipped, the last command holds; this
# many such states in a row on a clock of their own are a clock jump: SAFE_STOP, and
# ~reset_fault takes the new clock.
max_state_gap_s: 0.5                # longer than the dropouts ridden through (100 ms)
state_jump_confirm_states: 5        # 5 ms of a consistent new clock at 1 kHz

# Elastic joints and the delayed command path (issue 11; docs/controller.md, "Elastic joints").
# The iiwa reports the motor-side position; the law works on the link side q = theta - tau_J / K.
# ASSUMPTION: K is the robot's identified joint stiffness. No published identification of the
# iiwa 7 exists: these are the simulated rig's (launch_ros1/config/sim.yaml); on the real robot
# identify them (a static push against each joint, K = delta tau_J / delta theta) and set them here.
# These keys (and observer/gain_per_s) DIFFER from the header's defaults, which are a rigid robot
# with an instant command path (the unit tests' rig); on a rigid robot leave K and the inertia out.
joint_stiffness_Nm_per_rad: [10000.0, 10000.0, 6000.0, 6000.0, 4000.0, 2000.0, 2000.0]
link_rate_filter_s: 0.003           # low-pass of d(tau_J)/dt in the link-side velocity (only with link_velocity_observer_rad_s 0)
link_velocity_observer_rad_s: 0.0   # > 0: the link velocity from a state observer of the links (driven by tau_J, corrected by
                                    #   theta - tau_J / K) at this bandwidth. 150 removed the false contacts (the filtered derivative's
                                    #   lag of the joint oscillation, read as up to 7 N on a free board: bench_observer_free) but
                                    #   detected a push 9 to 186 ms late (bench_haptic_controller): off until that is solved
link_torque_feedback_max: 0.5       # the law's gain on tau_J (K^-1 k_ii b_i) at most this: 1 oscillated at 500 Hz in HOLD
damp_motor_velocity: 1              # the joint-space damping acts on the motor velocity (collocated)
motor_inertia_kg_m2: [0.325, 0.325, 0.2, 0.2, 0.2, 0.075, 0.075]  # apparent: sim.yaml's motor_inertia / (1 + torque_feedback_gain) (ASSUMPTION, as K)
gain_transition_s: 0.05              # approach <-> hold gains ramp over 50 ms (a step was a false contact after each release, elastic rig)
loop_delay_s: 0.003                 # FRI's 1-2 ms plus the state's period: the damping each joint gets ...
damping_phase_lag_rad: 0.6          # ... is at most this * inertia / loop_delay_s (the motor's; phase margin 90 - 34 deg)

# Cartesian impedance of the panel frame (origin: centre of the touch surface; axes: base).
approach_stiffness_N_per_m: 6000.0        # while moving to and waiting at the contact point
approach_rot_stiffness_Nm_per_rad: 300.0  #   (softer left the board still settling when the hand came)
hold_stiffness_N_per_m: 20000.0           # static wall in contact: 30 N deflect it 1.5 mm
hold_rot_stiffness_Nm_per_rad: 300.0
damping_ratio: 0.8                        # of critical, for the effective mass and inertia below
effective_mass_kg: 4.0                    # the arm's apparent mass at the panel (for the damping)
effective_inertia_kg_m2: 0.8               # with the wrist motors behind it (sim.yaml motor_inertia / 4: 0.2, 0.075, 0.075): 0.15 left the board swinging 6 mm at 0.36 s half-periods after a path on the elastic rig
integral_gain_per_s: 4.0                  # free-motion integral that removes the gravity model's
integral_limit_N: 30.0                    #   static error before contact (frozen in contact), and its bounds
integral_limit_Nm: 3.0                    #   (the rotational part: joint friction holds the yaw back)
integral_zone_m: 0.02                     #   the integral runs only this close to the reference
posture_stiffness_Nm_per_rad: 10.0        # nullspace posture: keeps the elbow where it was
posture_damping_Nm_s_per_rad: 2.0
# posture_q_rad: [0.0, 0.52, 0.0, -1.57, 0.0, -0.52, 0.0]   # 7 joint angles; left out: the posture at start
pinv_damping_squared: 1.0e-4              # lambda^2 of the damped Jacobian pseudo-inverse (bounded at singularities)
joint_damping_Nm_s_per_rad: 5.0           # joint damping: in contact on every joint, in free motion its nullspace part only
joint_speed_brake_fraction: 0.7           # a joint faster than this fraction of its speed limit is braked ...
joint_speed_brake_Nm_s_per_rad: 20.0      # ... with this per rad/s above it

# Joint limits (the URDF's): repulsion this close to a position limit, SAFE_STOP past it or
# above this fraction of a velocity limit; torques clamped to this fraction of the effort limits.
joint_limit_zone_rad: 0.15
joint_limit_stiffness_Nm_per_rad: 300.0
joint_limit_damping_Nm_s_per_rad: 50.0    # in the zone, braking a joint that still moves toward its limit
velocity_limit_fraction: 0.9
reference_joint_speed_fraction: 0.6 # the board's path slows down wherever it would ask a joint for more than this
reference_rise_ratio: 1.25          #   and gets back to speed along a re-planned (jerk-limited) path once it may run this many times faster
torque_limit_fraction: 0.95
safe_stop_bandwidth_rad_s: 10.0     # SAFE_STOP's joint hold: critically damped at this bandwidth (through the mass matrix)

# Contact: f_perp (the push along the board normal, estimated from the joint torques).
contact_threshold_N: 3.0            # above: in contact (HOLD for a wall)
contact_threshold_moving_N: 8.0     # the threshold while the board's reference moves: dynamic model error
contact_onset_threshold_N: 3.0      # the observer's onset channel (observer/onset_gain_per_s) above this ...
contact_onset_confirm_N: 2.0        # ... with the main estimate above this: in contact (APPROACH, reference at rest)
contact_onset_board_speed_mps: 0.02  # ... and the board itself slower than this (an elastic board settling onto a stopped reference at 27-59 mm/s: false contacts)
contact_onset_board_speed_filter_s: 0.02  # ... its speed low-passed over this: a palm's impact moves the board within a tick, the settling lasts 0.1 to 0.4 s
contact_moving_speed_mps: 0.05      #   "moves": faster than this (a board that still slows to a halt counts as still)
release_threshold_N: 1.5            # below it for release_time_s: released (back to APPROACH)
release_time_s: 0.25
release_filter_s: 0.02              # f_perp low-passed with it above the release threshold (a push) restarts the release time
force_limit_N: 140.0                # ISO/TS 15066 quasi-static limit for the hand/palm: past it the board yields (at most 140)
yield_rate_per_s: 50.0              # how fast the reference backs off along the normal past the limit

# status.board_arrived: the reference at its goal and the board this close and this slow; it
# stays arrived until the *_leave_* bounds (a board settling at its goal crosses 1 cm/s more than once).
arrived_position_m: 0.002
arrived_position_leave_m: 0.003
arrived_angle_rad: 0.01
arrived_angle_leave_rad: 0.015
arrived_speed_mps: 0.01
arrived_speed_leave_mps: 0.025      # half the contact speed target

# Targets (/hwall/target).
target_timeout_s: 0.5               # no target message for this long: stale, the board holds
max_target_distance_m: 1.6          # contact points farther from the base are rejected
door_max_stiffness_N_per_m: 1000.0  # a door target's spring at most this: in series with the hold stiffness
                                    #   (20000 N/m) it feels 4.8 % soft, inside the 5 % door force target
door_max_damping_Ns_per_m: 200.0    # a door target's damper at most this: a 0.7 m/s push meets 140 N (ISO/TS 15066)
door_virtual_mass_kg: 0.2           # the door leaf as felt at the contact point (its inertia m ddx is felt beside k dx)
door_contact_threshold_N: 2.0       # f_perp that starts the door's swing (lower than a wall's: a door yields anyway)
door_engage_distance_m: 0.01        # ... with the board this close to the leaf; short of it the board stops as a wall's
door_max_angle_rad: 1.2             # the door opens at most this far (and only where the map says the board can follow)
door_max_closing_speed_mps: 0.15    # the door closer: after release the spring shuts the door no faster than this
door_impact_damping_Ns_per_m: 40.0  # extra door damping as the door leaves its frame (a tap does not swing it back into the hand) ...
door_impact_damping_time_s: 0.05    # ... decaying with this time constant
door_swing_check_step_rad: 0.03490658503988659  # 2 deg: the swing is checked on the map at this step (it stops where the board cannot follow) ...
door_min_swing_rad: 1.0e-3          # ... but opens at least this far
door_rest_angle_rad: 1.0e-4         # a released door this close to shut and ...
door_rest_rate_rad_s: 1.0e-3        # ... this slow is shut: it waits for the next push
door_impedance: 1                   # the hand's door is an impedance on the measured board (the estimate only in the low-passed, bounded door_force_* loop)
                                    #   (DIFFERS from the header's 0, the admittance: on the elastic iiwa the observer's
                                    #   error as the joint springs wind up drove the admittance into a SAFE_STOP)
door_force_gain: 2.0                # the impedance door's force loop (docs/controller.md, "Doors"): the law's force less 2 (f_perp - f_law) ...
door_force_limit_N: 5.0             # ... at most this (the arm's friction and inertia it cancels: 2 to 5 N) ...
door_force_filter_s: 0.02           # ... on f_perp - f_law low-passed (unfiltered it excites the elastic arm's joint modes)
door_friction_coulomb_Nm: [0.24, 0.24, 0.16, 0.16, 0.08, 0.04, 0.04]  # the impedance door's motor friction compensation: 80 % of sim.yaml's (ASSUMPTION, as K; at most the true friction: passive)
door_friction_speed_rad_s: 0.01     # ... ramping in up to this joint speed (0 at rest: no dither)
                                    #   (the four door_force_* / door_friction_coulomb_Nm DIFFER from the header's 0 / none:
                                    #   they act on the impedance door only, the elastic iiwa's; docs/controller.md, "Doors")
map_margin_m: -1.0                  # s-margin of the reachability lookup; < 0: the map's own

# Speed and separation monitoring against the user's hand (/hwall/user; in the simulated rig
# from the simulator's truth): the board's speed toward the hand is held to what lets it brake
# to ssm_contact_speed_mps before the hand can touch it (docs/controller.md).
ssm_contact_speed_mps: 0.04         # issue 11 wants <= 0.05 m/s of the board, which overshoots its reference a little (0.0516 at 0.05)
ssm_reaction_time_s: 0.1            # the board's lag behind a slowing reference: 50 ms let it meet a hand at 0.057 m/s (test_separation_monitor)
ssm_decel_mps2: 2.5                 # the braking the limit plans with: half of motion/accel_mps2
ssm_hand_radius_m: 0.05             # the hand as a ball about the palm centre (palm breadth 85 to 95 mm)
ssm_tracking_margin_m: 0.02         # the tracker's error, added to the hand
ssm_board_half_width_m: 0.2         # the board (description/hwall_rig.urdf: 0.4 x 0.3 m)
ssm_board_half_height_m: 0.15
ssm_hand_timeout_s: 0.1             # a hand measured longer ago is unknown (3 frames at 30 Hz): no limit
ssm_forearm_length_m: 0.3           # the hand's ball swept toward the user (the forearm): a board that comes late does not slide in front of the hand
# Hand-aware braking (docs/controller.md, "Hand-aware braking"): a tracked hand that will reach the
# wall before the board stops the board (status hand_first_brake); a hand lost near the board holds it.
hand_first_brake: 1                 # 0: off
hand_first_margin_s: 0.05           # the hand reaches the wall's plane this much before the board's reference arrives
hand_first_min_speed_mps: 0.2       # ... moving toward it at least this fast (slower: not reaching)
hand_lost_hold_s: 1.0               # a hand lost while the board was slowed for it: hold up to this long (or until it is back)

# Stalled goal: out of contact, short of its goal, slower than stall_speed_mps and no closer
# by stall_progress_m / _rad for stall_window_s: status.goal_stalled (issue 11: within 0.5 s).
# ELASTIC ROBOT (differs from the header's 10 / 15 mm, the rigid rig's): the elastic rig's board
# lags its reference by more than 10 mm in fast moves, and pausing the path there left the
# observer false contacts (bench_haptic_controller --real-only: 5 false onsets in 4 touches,
# colocation 33 mm; with 30 / 40 mm none, 0.56 mm over 10 touches). A blocked board then
# pushes up to 6000 N/m x 40 mm + 30 N = 270 N on a rigid obstacle (not a hand: a hand is a
# contact, and in contact force_limit_N applies).
path_lead_slow_m: 0.03              # the path slows while the board lags it by more than this ...
path_lead_stop_m: 0.04              # ... and pauses here
stall_window_s: 0.3
stall_progress_m: 0.001
stall_progress_rad: 0.002
stall_speed_mps: 0.02

# Collision reaction (docs/controller.md, "Collision reaction"): out of contact, the observer's
# whole force on the board (any direction) above these stops the board where it is, compliant;
# it goes on once the force has been below collision_release_N for collision_resume_s.
collision_threshold_N: 12.0         # the reference at rest (above contact_threshold_N: a push on the face is a contact first)
collision_threshold_moving_N: 20.0  # the reference moving (above contact_threshold_moving_N)
collision_release_N: 5.0
collision_resume_s: 1.0
collision_yield_N: 50.0             # held, the board yields beyond this much of the approach spring (springs back <= 8 mm)
collision_yield_Nm: 5.0             # ... and beyond this much of the rotational one

# Momentum observer (our own, KDL::ChainExternalWrenchEstimator's discretisation): the main force estimate.
observer:
  sample_frequency_Hz: 1000.0       # must be 1 / tick_s
  gain_per_s: 200.0                 # bandwidth: a 5 ms time constant (400 on the elastic rig: the link-side
                                    #   velocity's noise, K^-1 d(tau_J)/dt, kept the estimate above the release threshold)
  onset_gain_per_s: 400.0           # the onset channel (off, 0, in the header): the same residual at 2.5 ms, no low-pass (contact onset
                                    #   only; realistic rig: contact_detect max 8 -> 4 ms)
  filter_constant: 0.5              # KDL's low-pass on the measured torques (0..1)
  pinv_eps: 1.0e-5                  # SVD threshold of the Jacobian pseudo-inverse
  pinv_max_iterations: 150
  g_Base_m_s2: [0.0, 0.0, -9.81]    # gravity in the base frame (the base stands upright)

# The baseline force estimate (status.wrench_static): pinv(J^T) (g(q) - tau_measured), its
# pseudo-inverse damped near singular postures. J's singular values (m for the translation
# rows, 1 for the rotation rows) are 0.06..2 at the rig's board poses.
static_estimator:
  damp_below_sigma: 0.05            # singular values above this are inverted exactly
  max_damping: 0.05                 # the damping at sigma = 0; with it >= damp_below_sigma the gain from
                                    #   torque (noise) to wrench is at most 1 / damp_below_sigma = 20 N per N m

# Board motion to the contact point: jerk-limited, per path coordinate of the panel centre
# and its yaw; the header's values, which bench_haptic_controller measures. These were 0.45
# m/s and 0.5 rad/s while nothing else bounded the joints (a diagonal move at 1 m/s drove A2
# past 90 % of its limit, a SAFE_STOP); the path now runs slower wherever a joint would pass
# reference_joint_speed_fraction of its limit, and the joint speed brake acts past
# joint_speed_brake_fraction. On the real robot near people, lower speed_mps first.
motion:
  path: cylindrical                 # r, azimuth, z about the base axis: arcs round the robot
                                    #   (cartesian: straight chords, which cut the workspace's inner
                                    #   edge between far apart touches and run the elbow into its limit)
  speed_mps: 1.0                    # cylindrical: the azimuth's too, along the arc at the move's radius; at most 1.4
                                    #   (ISO/TS 15066 transient hand contact: 280 N / sqrt(0.52 kg * 75 N/mm))
  accel_mps2: 5.0
  jerk_mps3: 50.0
  yaw_rate_rad_s: 1.5
  yaw_accel_rad_s2: 8.0
  yaw_jerk_rad_s3: 80.0
  replan_tolerance_m: 5.0e-4        # goal moves smaller than these are ignored while moving
  replan_tolerance_rad: 1.0e-3
  min_arc_radius_m: 0.4             # cylindrical: the azimuth's limits are the arc's at the move's radius,
                                    #   but at least this (nearer the axis the joints' speed limits bound the board)
