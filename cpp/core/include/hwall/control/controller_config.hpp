// The haptic controller's configuration, described once. `ControllerConfig` holds the
// values; `visitFields` lists every field once with its name, its valid range and a one-line
// doc. Everything else is derived from that list: validateControllerConfig (range checks plus
// the few relations between fields, below), hwall_controller_node's ROS parameters (key: the
// name with '/' for '.'; unknown keys refused), the Python schema (`_core.controller_config_schema()`,
// which tests/python/test_controller_yaml.py checks launch_ros1/config/controller.yaml
// against) and the benchmark's `--set NAME=VALUE` (setControllerConfigField).
//
// To add a field: a member with its default here, one line in visitFields, one key in
// controller.yaml. Nothing else lists the fields.
#pragma once

#include <Eigen/Core>

#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/control/force_estimation.hpp"
#include "hwall/geometry/angles.hpp"

namespace hwall::control {

struct ControllerConfig {
  double tick_s = 1e-3;
  // ---- The command's gravity part, and the dry run (docs/real_robot.md) -------------------
  // The law computes the whole joint torque the arm needs, gravity g(q) included. A robot that
  // compensates gravity itself (KUKA's FRI in torque mode: the commanded torque is added to
  // the robot's own gravity compensation, computed with the load data set on the cabinet)
  // must get the command without g(q): robot_compensates_gravity = 1. The simulator, which
  // applies the command as it is, needs 0. The torque clamp acts on the whole torque before
  // g(q) is taken out, so the robot's total stays within torque_limit_fraction.
  int robot_compensates_gravity = 0;
  // 1: every stage runs (the state checks, the estimators, the targets' map lookups, the
  // modes, the status) but the command is only the gravity torque g(q): the arm floats and
  // the board does not move. With robot_compensates_gravity the command is then ZERO. For a
  // first check on hardware.
  int dry_run = 0;
  // ---- Tick timing (issue 11): the measured period and the deadline monitor --------------
  // update() integrates the measured period: the state's t_s minus the last usable state's.
  // Up to max_period_s it is integrated as measured; a longer one is a gap in the stream (a
  // lost packet is 2 ms at 1 kHz): the tick steps the reference, the door, the integrals and
  // the timers by max_period_s only (nothing jumps after a gap), and the momentum observer
  // restarts at the state (its integral has no measurement for the gap). Not a fault: the
  // state is good (a watchdog on the stream decides about gaps). observer.gain_per_s *
  // max_period_s < 1 keeps the observer's step monotone.
  double max_period_s = 2e-3;
  // status.timing counts periods above late_period_s (FRI's 1 ms plus half a period of
  // jitter) and update() work above update_work_budget_s (the caller's measurement, passed
  // with noteUpdateWork: half the 1 ms period, the rest is the node's sending and receiving).
  double late_period_s = 1.5e-3;
  double update_work_budget_s = 5e-4;
  // ---- end of tick timing ------------------------------------------------------------------
  // The state stream's time base (state_time.hpp): a state more than max_state_gap_s after
  // the last accepted one, or not after it, is an outlier and is skipped; this many outliers
  // in a row on a clock of their own are a clock jump (SAFE_STOP, resetFault takes the new
  // clock). 0.5 s: longer than any dropout the controller rides through (the 100 ms of issue
  // 11's fault list), short enough that no stale state is integrated as a period.
  double max_state_gap_s = 0.5;
  int state_jump_confirm_states = 5;  // 5 ms of a consistent new clock at 1 kHz
  // ---- Elastic joints and a delayed command path (issue 11, the realistic rig) ------------
  // The iiwa's joints are series-elastic and it reports the MOTOR-side position theta; its
  // torque sensors read the spring, tau_J = K (theta - q). With joint_stiffness_Nm_per_rad
  // (one per joint; empty: rigid joints, the state is used as reported) the controller works
  // on the link-side estimate q = theta - K^-1 tau_J, qdot = thetadot - K^-1 d(tau_J)/dt (the
  // derivative low-passed with link_rate_filter_s): kinematics, both estimators and the
  // impedance law all see the link (Albu-Schaeffer, Ott, Hirzinger, IJRR 2007; Ott 2008,
  // ch. 4). ASSUMPTION: K is the robot's identified joint stiffness; no published value for
  // the iiwa 7 exists, the values in controller.yaml are the simulated rig's (sim.yaml).
  Eigen::VectorXd joint_stiffness_Nm_per_rad;
  double link_rate_filter_s = 2e-3;
  // The link-side velocity from a state observer of the links instead of the filtered
  // derivative (> 0; 0: thetadot - K^-1 d(tau_J)/dt low-passed with link_rate_filter_s). The
  // measured joint torque tau_J is the links' own input, so their model predicts the link
  // velocity, vhat' = M^-1 (tau_J - C vhat - g) + w^2 e, and the link position measured as
  // theta - K^-1 tau_J corrects it, qhat' = vhat + 2 w e, e = q - qhat (critically damped at
  // this bandwidth, rad/s). The filtered derivative lags the elastic arm's own joint
  // oscillation (its error grows with the third derivative of tau_J), and the momentum observer
  // read that lag as a push: up to 7 N on a free board at rest, 19 N in its onset channel
  // (bench_observer_free); the state observer's error comes only from the external force
  // (a second-order lag at w) and the model's. Higher w: faster, noisier (bench_observer_free).
  // Off (0) by default and in controller.yaml: at 150 rad/s the realistic rig's false contacts
  // went (bench_quick_users seeds 11-15: 42 -> 0) but a push on the board reached the estimate
  // through that lag, 9 to 186 ms late (bench_haptic_controller real touches; 2 to 4 ms with the
  // filtered derivative), and one hard hit on a late board's edge ended in a joint-speed SAFE_STOP.
  double link_velocity_observer_rad_s = 0.0;
  // The impedance law's position feeds the measured torque back: q = theta - K^-1 tau_J puts
  // K^-1 times the law's joint stiffness k_ii = (J^T K_Cart J)_ii on tau_J, a positive torque
  // feedback that oscillates at the Nyquist rate once k_ii / K_i reaches 1 (the hold's 20 kN/m
  // is about that at A2). The law therefore uses q = theta - K^-1 (g + b_i (tau_J - g)), b_i =
  // min(1, link_torque_feedback_max K_i / k_ii): exact for the gravity deflection (Ott's
  // q-bar), and the external load's deflection compensated as far as that gain allows.
  // Kinematics and the estimators use the full link-side estimate (no feedback loop).
  double link_torque_feedback_max = 0.5;
  // 1: the joint-space damping acts on the motor velocity thetadot (collocated with the
  // motor torque: passive whatever the joint spring; Albu-Schaeffer et al. 2007, sec. 4);
  // 0: on the link-side estimate. Only with joint_stiffness_Nm_per_rad.
  int damp_motor_velocity = 1;
  // Damping through a delayed torque path: a joint of inertia m_ii damped by d through a loop
  // delay T has its crossover at d / m_ii and a phase margin pi/2 - T d / m_ii. Every joint's
  // total damping (the Cartesian damping seen at the joint, J^T D J, plus joint damping) is
  // bounded to d_ii <= damping_phase_lag_rad * m_ii / loop_delay_s (M(q)'s diagonal this
  // tick) by scaling its row and column (which keeps the damping matrix positive
  // semi-definite). loop_delay_s = 0: no bound (an instant command path).
  // With elastic joints and damp_motor_velocity the damping acts on the motor, which above the
  // joint's resonance (~28 Hz on the rig) moves alone: the bound's inertia is then the motor's
  // apparent inertia behind the robot's torque loop (rotor x gear ratio^2 / (1 + torque
  // feedback gain); ASSUMPTION as for the stiffness: the rig's, sim.yaml). Empty: M_ii.
  Eigen::VectorXd motor_inertia_kg_m2;
  double loop_delay_s = 0.0;
  // The switch between approach and hold gains is a ramp over this time (0: a step). A step
  // is a torque step through the elastic joints, which the link-side velocity (a filtered
  // derivative of tau_J) follows late: the observer saw 3 to 14 N for a few ms after each
  // release and reported a false contact.
  double gain_transition_s = 0.0;
  double damping_phase_lag_rad = 0.6;
  // ---- end of elastic joints and delay ----------------------------------------------------
  // Cartesian impedance, panel frame origin, base-frame axes. Translational N/m, rotational
  // N m/rad; damping as ratio of critical for an effective mass / inertia.
  // Approach: stiff enough that the board has settled at the contact point before the hand
  // comes (3000 N/m and 100 N m/rad left it still converging in 24 of 60 benchmark touches;
  // the yaw was the slow part).
  double approach_stiffness_N_per_m = 6000.0;
  double approach_rot_stiffness_Nm_per_rad = 300.0;
  double hold_stiffness_N_per_m = 20000.0;
  double hold_rot_stiffness_Nm_per_rad = 300.0;
  double damping_ratio = 0.8;
  double effective_mass_kg = 4.0;
  // The board's rotational inertia as the damping sees it, with the wrist's motors behind
  // it on elastic joints (the rig's apparent motor inertias 0.2, 0.075, 0.075 kg m^2 on
  // J5-J7): at 0.15 the board still swung 6 mm (0.36 s half-periods, J5 and J7 at +-1 rad/s)
  // half a second after a path ended on the realistic rig, and the hand met it at 42 to
  // 63 mm/s (docs/controller.md, "Elastic joints").
  double effective_inertia_kg_m2 = 0.8;
  double integral_gain_per_s = 4.0;      // of the free-motion co-location integral
  double integral_limit_N = 30.0;
  double integral_limit_Nm = 3.0;
  // The integral runs only while the board is this close to its reference (far off, the
  // error is the path's, not the gravity model's).
  double integral_zone_m = 0.02;
  double posture_stiffness_Nm_per_rad = 10.0;  // nullspace
  double posture_damping_Nm_s_per_rad = 2.0;
  Eigen::VectorXd posture_q_rad;         // empty: the posture at start()
  // Damped pseudo-inverse J^+ = J^T (J J^T + lambda^2 I)^-1 of the nullspace projector and the
  // reference's joint speeds: lambda^2 keeps it bounded at a singularity.
  double pinv_damping_squared = 1e-4;
  // Joint damping. In contact and in HOLD and DOOR (a door from its target on: the hand's
  // first tap meets the closed light door) it acts on every joint and damps the hand's
  // impact; in IDLE and APPROACH only its nullspace part acts (through the posture's
  // projector): it damps the elbow's self-motion (at 2 N m s/rad that took A4 to 90 % of its
  // speed limit on the rig with 5 % mass error) without dragging the board off its path
  // (on every joint it held the board's orientation up to 7 deg behind the reference, and
  // the board then settled with a time constant of about 1 s).
  double joint_damping_Nm_s_per_rad = 5.0;
  // Joint speed brake: a joint faster than joint_speed_brake_fraction of its velocity limit
  // gets joint_speed_brake_Nm_s_per_rad per rad/s above it against its motion (in free motion
  // no joint damping holds a fast joint back any more). Between the path's
  // reference_joint_speed_fraction, which it must not fight, and the safe stop's
  // velocity_limit_fraction.
  double joint_speed_brake_fraction = 0.7;
  double joint_speed_brake_Nm_s_per_rad = 20.0;
  // Joint limits: repulsion within joint_limit_zone_rad of a position limit; SAFE_STOP past
  // it, or past velocity_limit_fraction of a velocity limit; torque commands clamped to
  // torque_limit_fraction of the URDF's effort limits.
  double joint_limit_zone_rad = 0.15;
  double joint_limit_stiffness_Nm_per_rad = 300.0;
  double joint_limit_damping_Nm_s_per_rad = 50.0;  // in the zone, while moving toward the limit
  double velocity_limit_fraction = 0.9;
  // The board's path runs slower wherever it would ask a joint for more than this fraction
  // of its velocity limit (the Cartesian limits in `motion` do not bound joint speeds). It
  // slows at once and gets back to full speed along a re-planned path (stages::stepTimeScale),
  // once the speed it may have is reference_rise_ratio times the one it has (or full speed):
  // smaller rises wait, so a limit that wavers does not re-plan every tick.
  double reference_joint_speed_fraction = 0.6;
  double reference_rise_ratio = 1.25;
  double torque_limit_fraction = 0.95;
  // SAFE_STOP's joint hold: critically damped at this bandwidth on every joint whatever the
  // posture (the mass matrix scales spring and damper; a fixed joint gain rings on the shoulder).
  double safe_stop_bandwidth_rad_s = 10.0;
  // Contact.
  double contact_threshold_N = 3.0;
  // While the reference moves faster than contact_moving_speed_mps (the observer then carries
  // the dynamic model's error). Not from 2 cm/s: a board met while it still slows to a halt
  // (at 4..5 cm/s) was detected only 180 ms after the true force passed 3 N.
  double contact_threshold_moving_N = 8.0;
  double contact_moving_speed_mps = 0.05;
  // The onset channel (observer.onset_gain_per_s > 0, force_estimation.hpp): in APPROACH with
  // the reference at rest (where contact_threshold_N applies), its f_perp above
  // contact_onset_threshold_N while the main estimate is above contact_onset_confirm_N is a
  // contact too. The channel is faster and noisier (its noise is the link-side velocity's
  // times its gain: alone it passed 4 N without a hand 21 times in a 125 s session); the
  // main estimate's agreement is what keeps its noise out.
  double contact_onset_threshold_N = 3.0;
  double contact_onset_confirm_N = 2.0;
  // ... and only while the board itself (the measured, link-side twist) is slower than
  // contact_onset_board_speed_mps: an elastic board still settling onto a reference that
  // has stopped (at 5 to 60 mm/s for up to 0.4 s) showed the onset channel 4.4 to 5.8 N
  // with the main estimate at 2.0 to 2.3 N and no hand (bench_haptic_controller, realistic
  // rig: 4 false contacts in 27 touches). The main estimate's thresholds are unchanged.
  // 0.02, not 0.01: at 0.01 a board arriving 6 ms before the palm at 9 mm/s was found only by
  // the main estimate, 6 ms late (docs/controller.md); the false contacts were at 27-59 mm/s.
  double contact_onset_board_speed_mps = 0.02;  // 0: off
  double contact_onset_board_speed_filter_s = 0.02;
  double release_threshold_N = 1.5;
  double release_time_s = 0.25;
  // The time below release_threshold_N restarts only when f_perp low-passed with this time
  // constant is above it (a push), not on one tick's noise above it.
  double release_filter_s = 0.02;
  double force_limit_N = 140.0;          // ISO/TS 15066 quasi-static limit, hand/palm
  double yield_rate_per_s = 50.0;        // how fast the reference backs off past the limit
  // status.board_arrived: the reference at its goal and the board within arrived_position_m,
  // arrived_angle_rad and slower than arrived_speed_mps; it stays arrived until the *_leave_*
  // bounds (hysteresis: a board settling at its goal crosses 1 cm/s more than once; 2.5 cm/s
  // is half the contact speed target).
  double arrived_position_m = 0.002;
  double arrived_position_leave_m = 0.003;
  double arrived_angle_rad = 0.01;
  double arrived_angle_leave_rad = 0.015;
  double arrived_speed_mps = 0.01;
  double arrived_speed_leave_mps = 0.025;
  // Targets.
  double target_timeout_s = 0.5;
  double max_target_distance_m = 1.6;
  // A door target's spring and damper (HapticTarget) at most these. The board renders the
  // door through its hold impedance, in series with it: a door spring k under the hold
  // stiffness K feels like k K / (k + K), 1000 N/m under 20000 N/m 4.8 % soft, inside issue
  // 11's 5 % door force error. 200 N s/m: a push at 0.7 m/s (a quick hand) meets 140 N, the
  // ISO/TS 15066 quasi-static hand limit (force_limit_N).
  double door_max_stiffness_N_per_m = 1000.0;
  double door_max_damping_Ns_per_m = 200.0;
  double door_virtual_mass_kg = 0.2;         // m ddx is felt beside k dx: 1 kg gave 0.5 N at a hand's 0.5 m/s^2
  double door_contact_threshold_N = 2.0;     // f_perp that starts a door's swing
  // A contact engages the door only with the board this close to the leaf: engaging puts the
  // reference on the leaf, so a contact met on the way (a hand, an obstacle, a false onset of
  // the accelerating elastic arm) would jump the reference by the rest of the way (0.46 m in
  // the soak: a joint-speed SAFE_STOP). Short of it, the board stops as a wall's does.
  double door_engage_distance_m = 0.01;
  double door_max_angle_rad = 1.2;
  double door_max_closing_speed_mps = 0.15;  // the door closer: the spring never shuts it faster
  // Extra door damping when the leaf leaves its frame, decaying over door_impact_damping_time_s
  // (DoorParams::impact_damping_Ns_per_m: a tap does not send the light leaf swinging back into
  // the hand).
  double door_impact_damping_Ns_per_m = 40.0;
  double door_impact_damping_time_s = 0.05;
  // The door's swing is checked on the map every door_swing_check_step_rad (with each
  // angle's own yaw): it stops opening where the board can no longer follow, but opens at
  // least door_min_swing_rad (a door model needs a swing).
  double door_swing_check_step_rad = 2.0 * geometry::kPi / 180.0;
  double door_min_swing_rad = 1e-3;
  // A released door closer than door_rest_angle_rad and slower than door_rest_rate_rad_s is
  // shut: it waits for the next push.
  double door_rest_angle_rad = 1e-4;
  double door_rest_rate_rad_s = 1e-3;
  // How an engaged door is rendered while the hand is on it (docs/controller.md, "Doors"):
  // 0, an admittance: the door model is driven by f_perp and the board follows it stiffly
  // (exact on a rigid arm, whose observer is exact); 1, an impedance: the door takes the
  // board's measured motion along its swing, the board is free along the swing but for the
  // door law's force k dx + b dx' (and the door closer), stiff across it. No force estimate
  // drives the door's motion (only the low-passed, bounded correction below): on elastic
  // joints the observer's error while the springs wind up (+12 N within 10 ms of a 4 N tap,
  // bench_haptic_controller --door-trace) drove the admittance away. Released, either door closes as the model's own spring swings it.
  int door_impedance = 0;
  // Beside the door law k dx + b dx' the hand on an impedance-rendered door feels the arm:
  // the motors' Coulomb friction, which sits before the joint torque sensors and under the
  // robot's own torque loop (0.05 to 0.3 N m per joint: 2 to 5 N at the board in a swing), and
  // the arm's inertia. Two terms take it off (docs/controller.md, "Doors"), both only while
  // the hand is on an engaged impedance door (door_impedance 1):
  // - Motor friction compensation: each joint gets f_c sat(thetadot / door_friction_speed_rad_s),
  //   thetadot the velocity the joint damping acts on (the motor's with damp_motor_velocity 1),
  //   f_c = door_friction_coulomb_Nm (one per joint; empty: none), weighted from 0 at a push of
  //   release_threshold_N to 1 at door_contact_threshold_N. Dither-free: 0 at rest, no sign
  //   switching on noise. Passive while f_c is at most the joint's true Coulomb friction: its
  //   power f_c |thetadot| min(1, |thetadot| / v_s) is at most what that friction dissipates.
  // - A force loop on the leaf's normal: the law's force is lowered by
  //   c = clamp(door_force_gain e, +-door_force_limit_N a), e = f_perp - f_law through a
  //   first-order low-pass of door_force_filter_s (0 below release_threshold_N: a hand
  //   letting go), a = 1 - exp(-t_open / door_impact_damping_time_s) (a palm's arrival knocks
  //   10 to 15 N against the arm's inertia; taken off the law it threw the board off the palm).
  //   Without the low-pass the loop excites the elastic arm's joint modes, which the observer
  //   reads as a push of +-20 N (door_force_gain 4: f_est -12 to +41 N, the true force smooth).
  // 0: off (the header's default; controller.yaml sets both).
  double door_force_gain = 0.0;
  double door_force_limit_N = 0.0;
  double door_force_filter_s = 0.0;
  Eigen::VectorXd door_friction_coulomb_Nm;
  double door_friction_speed_rad_s = 0.01;
  double map_margin_m = -1.0;            // < 0: the map's own lookup margin
  // Speed and separation monitoring against the user's hand (separation_monitor.hpp). The
  // board's speed toward the hand may be at most what lets it brake to ssm_contact_speed_mps
  // before the hand can touch it (0.04 m/s: issue 11 asks for 0.05 m/s of the board, which
  // overshoots its reference's speed by a few percent: 0.0516 m/s at 0.05): with the hand's own approach speed,
  // the controller's reaction time (the board's lag behind a slowing reference: the
  // impedance's damped time constant 1 / (zeta w) is 32 ms at 6000 N/m and 4 kg, but with
  // 50 ms the board met a hand that came first at 0.057 m/s in test_separation_monitor;
  // 100 ms holds it; the hand measurement's age the monitor adds) and a braking deceleration (half
  // of motion.accel_mps2: the board follows a slowing reference with headroom). The hand is
  // a ball of ssm_hand_radius_m (a palm of 85 to 95 mm breadth) grown by the tracker's
  // error, the board a ssm_board_half_width_m x ssm_board_half_height_m rectangle (the rig's
  // 0.4 x 0.3 m board, description/hwall_rig.urdf). The ball is swept ssm_forearm_length_m from
  // the palm toward the user (the target wall's normal): the forearm (the simulated user's is
  // 0.27 m elbow to wrist at 1.75 m, hwall::sim::UserBodyParams; 0.3 m with the wrist), so that a board
  // that comes after the palm went through the wall does not slide in front of the hand. A
  // hand not tracked, or measured longer than ssm_hand_timeout_s ago (3 frames of the 30 Hz
  // depth camera), is unknown: no limit.
  double ssm_contact_speed_mps = 0.04;
  double ssm_reaction_time_s = 0.1;
  double ssm_decel_mps2 = 2.5;
  double ssm_hand_radius_m = 0.05;
  double ssm_tracking_margin_m = 0.02;
  double ssm_board_half_width_m = 0.2;
  double ssm_board_half_height_m = 0.15;
  double ssm_hand_timeout_s = 0.1;
  double ssm_forearm_length_m = 0.3;
  // Hand-aware braking (hand_braking.hpp). Out of contact in APPROACH, a tracked hand that will
  // reach the target wall's plane (constant velocity, at least hand_first_min_speed_mps toward
  // it, crossing within the board's rectangle grown by the hand's ball) more than
  // hand_first_margin_s before the board's reference arrives there: the board stops (the
  // trajectory's jerk-limited stop) and waits until the hand no longer comes (it stopped, went
  // back or is past the plane); status.hand_first_brake says so (hand_first_brake 0: off). A hand
  // lost (confidence 0 or older than ssm_hand_timeout_s) while the separation monitoring was
  // slowing the board for it: the board stops where it is and holds for up to hand_lost_hold_s
  // or until the hand is tracked again (status.hand_lost_hold); no braking decision is taken on
  // the stale hand. A hand lost far from the board, or never seen, leaves the board free (no
  // limit), as before.
  int hand_first_brake = 1;
  double hand_first_margin_s = 0.05;
  double hand_first_min_speed_mps = 0.2;
  double hand_lost_hold_s = 1.0;
  // Stalled goal (goal_monitor.hpp): out of contact, short of its goal (beyond the arrived_*_leave
  // bounds), slower than stall_speed_mps and with neither the distance nor the angle to the
  // goal shrinking by stall_progress_m / _rad for stall_window_s, the board is stalled
  // (status.goal_stalled, Fault::kGoalStalled). 0.3 s: issue 11 asks for a report within
  // 0.5 s of the board stopping; a board that settles at its goal does so at 1 mm per 30 ms
  // or faster (the approach impedance's time constant), so a 1 mm gain in 0.3 s is progress.
  // The path pauses while the board lags its reference by more than path_lead_slow_m (slowing
  // to a stop at path_lead_stop_m): a blocked board then meets 6000 N/m x 15 mm = 90 N (plus
  // the integral's 30 N: 120 N, under the 140 N hand limit) instead of a pull that grows
  // until the torques clamp (on the rig the arm then whipped round the obstacle to a joint
  // velocity limit). Free approaches on the tests' rig lag by at most 4.4 mm.
  double path_lead_slow_m = 0.01;
  double path_lead_stop_m = 0.015;
  double stall_window_s = 0.3;
  double stall_progress_m = 0.001;
  double stall_progress_rad = 0.002;
  double stall_speed_mps = 0.02;
  // Collision reaction (collision_reaction.hpp): out of contact, the observer's whole force on
  // the board (any direction) above collision_threshold_N (collision_threshold_moving_N while
  // the reference moves faster than contact_moving_speed_mps) stops the board where it is;
  // while the collision lasts the reference follows a board pushed or pulled farther than
  // collision_yield_N / _Nm of the approach springs; it is over once the force has been below
  // collision_release_N for collision_resume_s (a board going to a goal goes on). The
  // thresholds sit above the observer's error without a contact (docs/controller.md,
  // "Collision reaction", measured on both rigs) and above the contact thresholds, so that a
  // push on the face is a contact first.
  double collision_threshold_N = 12.0;
  double collision_threshold_moving_N = 20.0;
  double collision_release_N = 5.0;
  double collision_resume_s = 1.0;
  double collision_yield_N = 50.0;
  double collision_yield_Nm = 5.0;
  MomentumObserverConfig observer;
  StaticWrenchEstimatorConfig static_estimator;  // the baseline estimate, status.wrench_static
  // Round the robot on arcs (BoardPath::kCylindrical): a straight chord between two far
  // apart touch points cuts the inner edge of the workspace, where the elbow meets its limit.
  BoardMotionLimits motion{BoardPath::kCylindrical};
};

// A field's valid values: finite and between min and max (each bound open or closed;
// infinite bounds mean no bound). Vector fields: every element.
struct FieldRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;
  bool max_open = false;

  bool contains(double value) const;
  std::string text() const;  // "> 0", ">= 0", "in (0, 1]", "finite"
};

namespace range {
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr FieldRange kFinite{};
inline constexpr FieldRange kPositive{0.0, kInf, true, false};
inline constexpr FieldRange kNonNegative{0.0, kInf, false, false};
inline constexpr FieldRange kAtLeastOne{1.0, kInf, false, false};
inline constexpr FieldRange openClosed(double lo, double hi) { return {lo, hi, true, false}; }
inline constexpr FieldRange closedOpen(double lo, double hi) { return {lo, hi, false, true}; }
inline constexpr FieldRange open(double lo, double hi) { return {lo, hi, true, true}; }
}  // namespace range

// What visitFields tells about a field. name: the parameter's name ("observer.gain_per_s"
// for nested ones; ROS key "observer/gain_per_s"); the unit is the name's suffix.
struct FieldSpec {
  const char* name;
  FieldRange range;
  const char* doc;
};

// Calls visitor(spec, field) for every field of `config` (ControllerConfig or const
// ControllerConfig), in a fixed order. Field types: double, int, Eigen::VectorXd (size 0 or
// one per joint), Eigen::Vector3d, BoardPath.
// Every field's range is one a real cell can run safely; where a standard or the robot's
// data sheet sets the bound it is named (docs/controller.md, "Parameter ranges"):
//   ISO/TS 15066 Annex A, hands and fingers: quasi-static 140 N, transient 280 N, effective
//     spring constant 75 N/mm, effective mass 0.6 kg; the largest speed of a transient
//     contact v = F / sqrt(mu k), mu the reduced mass of the hand and the board's effective
//     mass (4 kg): 280 / sqrt(0.52 * 75000) = 1.4 m/s;
//   the iiwa 7 R800 (reference/iiwa7_r800.md): wrist joints A6, A7 180 deg/s = 3.14 rad/s,
//     moving links and tool 16.1 kg, reach from the base 0.34 + 0.8 + 0.25 (flange, tool,
//     board) = 1.4 m, FRI periods 1 to 10 ms.
// Elsewhere the bound is a factor of about 10 around the benchmarked default (nothing
// beyond it was ever run) or a physical limit of the quantity, said in the doc.
template <class Config, class Visitor>
void visitFields(Config&& c, Visitor&& visit) {
  using namespace range;
  visit(FieldSpec{"tick_s", openClosed(0.0, 0.01), "the robot's state period (FRI: 1 to 10 ms): one update per state message"}, c.tick_s);
  visit(FieldSpec{"robot_compensates_gravity", FieldRange{0.0, 1.0, false, false}, "1: the robot adds its own gravity compensation (KUKA FRI torque mode): the command excludes g(q); 0: the command includes it (the simulator)"}, c.robot_compensates_gravity);
  visit(FieldSpec{"dry_run", FieldRange{0.0, 1.0, false, false}, "1: everything is computed, but the command is only g(q) (zero with robot_compensates_gravity): the board does not move"}, c.dry_run);
  // Tick timing (issue 11): measured period and deadline monitor.
  visit(FieldSpec{"max_period_s", openClosed(0.0, 0.01), "longer measured periods are a gap: a bounded step of this, the observer restarts"}, c.max_period_s);
  visit(FieldSpec{"late_period_s", openClosed(0.0, 0.01), "status.timing.late_periods counts measured periods above this"}, c.late_period_s);
  visit(FieldSpec{"update_work_budget_s", openClosed(0.0, 0.01), "status.timing.deadline_misses counts update() work above this (noteUpdateWork)"}, c.update_work_budget_s);
  visit(FieldSpec{"max_state_gap_s", openClosed(0.0, 1.0), "a state later than this after the last accepted one is an outlier (skipped)"}, c.max_state_gap_s);
  visit(FieldSpec{"state_jump_confirm_states", FieldRange{1.0, 100.0}, "this many outliers in a row on one clock: a clock jump (SAFE_STOP)"}, c.state_jump_confirm_states);
  // Elastic joints and delay (issue 11).
  visit(FieldSpec{"joint_stiffness_Nm_per_rad", openClosed(0.0, 1.0e5), "identified joint stiffness, one per joint: link-side q = theta - tau_J / K; empty: rigid joints"}, c.joint_stiffness_Nm_per_rad);
  visit(FieldSpec{"damp_motor_velocity", FieldRange{0.0, 1.0, false, false}, "1: the joint damping acts on the motor velocity (collocated); 0: on the link-side velocity"}, c.damp_motor_velocity);
  visit(FieldSpec{"link_torque_feedback_max", openClosed(0.0, 1.0), "the law's gain on the measured joint torque, K^-1 k_ii b_i, at most this"}, c.link_torque_feedback_max);
  visit(FieldSpec{"link_rate_filter_s", openClosed(0.0, 0.05), "low-pass time constant of d(tau_J)/dt in the link-side velocity"}, c.link_rate_filter_s);
  visit(FieldSpec{"link_velocity_observer_rad_s", FieldRange{0.0, 500.0}, "bandwidth of the link-side state observer that gives the link velocity (driven by tau_J, corrected by theta - tau_J / K); 0: the filtered derivative (link_rate_filter_s)"}, c.link_velocity_observer_rad_s);
  visit(FieldSpec{"motor_inertia_kg_m2", openClosed(0.0, 20.0), "apparent motor inertia behind the torque loop, one per joint: the delay bound's inertia for motor damping; empty: M_ii"}, c.motor_inertia_kg_m2);
  visit(FieldSpec{"gain_transition_s", FieldRange{0.0, 0.5}, "approach <-> hold gains ramp over this time; 0: a step"}, c.gain_transition_s);
  visit(FieldSpec{"loop_delay_s", FieldRange{0.0, 0.01}, "command path delay the damping must tolerate (state age + link + half a period); 0: no bound"}, c.loop_delay_s);
  visit(FieldSpec{"damping_phase_lag_rad", open(0.0, geometry::kPi / 2.0), "phase the delay may take at each joint's damping crossover"}, c.damping_phase_lag_rad);
  visit(FieldSpec{"approach_stiffness_N_per_m", openClosed(0.0, 20000.0), "translational stiffness while moving to and waiting at the contact point (at most the hold's default)"}, c.approach_stiffness_N_per_m);
  visit(FieldSpec{"approach_rot_stiffness_Nm_per_rad", openClosed(0.0, 1000.0), "rotational stiffness, same"}, c.approach_rot_stiffness_Nm_per_rad);
  visit(FieldSpec{"hold_stiffness_N_per_m", openClosed(0.0, 50000.0), "translational stiffness of a static wall in contact (2.5 x the benchmarked default)"}, c.hold_stiffness_N_per_m);
  visit(FieldSpec{"hold_rot_stiffness_Nm_per_rad", openClosed(0.0, 1000.0), "rotational stiffness, same"}, c.hold_rot_stiffness_Nm_per_rad);
  visit(FieldSpec{"damping_ratio", openClosed(0.0, 2.0), "Cartesian damping, ratio of critical for the effective mass and inertia"}, c.damping_ratio);
  visit(FieldSpec{"effective_mass_kg", openClosed(0.0, 16.1), "the arm's apparent mass at the panel (damping, feed-forward); at most the moving links' and tool's 16.1 kg"}, c.effective_mass_kg);
  visit(FieldSpec{"effective_inertia_kg_m2", openClosed(0.0, 1.5), "the arm's apparent inertia at the panel (10 x the default)"}, c.effective_inertia_kg_m2);
  visit(FieldSpec{"integral_gain_per_s", FieldRange{0.0, 20.0}, "free-motion co-location integral (0: off; at most half the approach bandwidth, 39 rad/s)"}, c.integral_gain_per_s);
  visit(FieldSpec{"integral_limit_N", FieldRange{0.0, 140.0}, "bound of the integral's force (at most the ISO/TS 15066 quasi-static hand limit)"}, c.integral_limit_N);
  visit(FieldSpec{"integral_limit_Nm", FieldRange{0.0, 30.0}, "bound of the integral's torque"}, c.integral_limit_Nm);
  visit(FieldSpec{"integral_zone_m", openClosed(0.0, 0.1), "the integral runs only this close to the reference"}, c.integral_zone_m);
  visit(FieldSpec{"posture_stiffness_Nm_per_rad", FieldRange{0.0, 100.0}, "nullspace posture spring"}, c.posture_stiffness_Nm_per_rad);
  visit(FieldSpec{"posture_damping_Nm_s_per_rad", FieldRange{0.0, 20.0}, "nullspace posture damper"}, c.posture_damping_Nm_s_per_rad);
  visit(FieldSpec{"posture_q_rad", FieldRange{-geometry::kPi, geometry::kPi}, "nullspace posture, one angle per joint; empty: the posture at start"}, c.posture_q_rad);
  visit(FieldSpec{"pinv_damping_squared", openClosed(0.0, 0.1), "lambda^2 of the damped Jacobian pseudo-inverse"}, c.pinv_damping_squared);
  visit(FieldSpec{"joint_damping_Nm_s_per_rad", FieldRange{0.0, 50.0}, "joint damping: all joints in contact, nullspace part in free motion"}, c.joint_damping_Nm_s_per_rad);
  visit(FieldSpec{"joint_speed_brake_fraction", openClosed(0.0, 1.0), "a joint faster than this fraction of its speed limit is braked"}, c.joint_speed_brake_fraction);
  visit(FieldSpec{"joint_speed_brake_Nm_s_per_rad", FieldRange{0.0, 200.0}, "the brake, per rad/s above that"}, c.joint_speed_brake_Nm_s_per_rad);
  visit(FieldSpec{"joint_limit_zone_rad", openClosed(0.0, 0.5), "joint-limit repulsion this close to a position limit"}, c.joint_limit_zone_rad);
  visit(FieldSpec{"joint_limit_stiffness_Nm_per_rad", FieldRange{0.0, 3000.0}, "joint-limit spring"}, c.joint_limit_stiffness_Nm_per_rad);
  visit(FieldSpec{"joint_limit_damping_Nm_s_per_rad", FieldRange{0.0, 500.0}, "joint-limit damper, toward the limit only"}, c.joint_limit_damping_Nm_s_per_rad);
  visit(FieldSpec{"velocity_limit_fraction", openClosed(0.0, 1.0), "SAFE_STOP above this fraction of a joint's velocity limit"}, c.velocity_limit_fraction);
  visit(FieldSpec{"reference_joint_speed_fraction", openClosed(0.0, 1.0), "the path slows where a joint would pass this fraction of its limit"}, c.reference_joint_speed_fraction);
  visit(FieldSpec{"reference_rise_ratio", openClosed(1.0, 4.0), "a slowed path goes back to speed once it may run this many times faster"}, c.reference_rise_ratio);
  visit(FieldSpec{"torque_limit_fraction", openClosed(0.0, 1.0), "torque commands clamped to this fraction of the effort limits"}, c.torque_limit_fraction);
  visit(FieldSpec{"safe_stop_bandwidth_rad_s", openClosed(0.0, 50.0), "SAFE_STOP joint hold, critically damped at this bandwidth"}, c.safe_stop_bandwidth_rad_s);
  visit(FieldSpec{"contact_threshold_N", openClosed(0.0, 20.0), "f_perp above it: in contact"}, c.contact_threshold_N);
  visit(FieldSpec{"contact_threshold_moving_N", openClosed(0.0, 40.0), "the threshold while the reference moves"}, c.contact_threshold_moving_N);
  visit(FieldSpec{"contact_moving_speed_mps", FieldRange{0.0, 0.5}, "the reference 'moves': faster than this"}, c.contact_moving_speed_mps);
  visit(FieldSpec{"contact_onset_threshold_N", openClosed(0.0, 20.0), "the onset channel's f_perp above it (the reference at rest): in contact"}, c.contact_onset_threshold_N);
  visit(FieldSpec{"contact_onset_confirm_N", openClosed(0.0, 20.0), "... while the main estimate's f_perp is above this"}, c.contact_onset_confirm_N);
  visit(FieldSpec{"contact_onset_board_speed_mps", FieldRange{0.0, 0.5}, "... and the board itself slower than this (0: off)"}, c.contact_onset_board_speed_mps);
  visit(FieldSpec{"contact_onset_board_speed_filter_s", openClosed(0.0, 0.5), "its speed low-passed over this (a palm's impact moves the board within a tick)"}, c.contact_onset_board_speed_filter_s);
  visit(FieldSpec{"release_threshold_N", openClosed(0.0, 20.0), "below it for release_time_s: released"}, c.release_threshold_N);
  visit(FieldSpec{"release_time_s", openClosed(0.0, 2.0), "how long below the release threshold"}, c.release_time_s);
  visit(FieldSpec{"release_filter_s", openClosed(0.0, 0.5), "f_perp low-passed with this time constant above the release threshold restarts the release time (a push; one tick's noise does not)"}, c.release_filter_s);
  visit(FieldSpec{"force_limit_N", openClosed(0.0, 140.0), "past it the board yields: at most ISO/TS 15066's quasi-static hand limit, 140 N"}, c.force_limit_N);
  visit(FieldSpec{"yield_rate_per_s", openClosed(0.0, 500.0), "how fast the reference backs off past the limit"}, c.yield_rate_per_s);
  visit(FieldSpec{"arrived_position_m", openClosed(0.0, 0.05), "board_arrived within this distance of the reference"}, c.arrived_position_m);
  visit(FieldSpec{"arrived_position_leave_m", openClosed(0.0, 0.05), "... and stays arrived until this far"}, c.arrived_position_leave_m);
  visit(FieldSpec{"arrived_angle_rad", openClosed(0.0, 0.1), "board_arrived within this rotation of the reference"}, c.arrived_angle_rad);
  visit(FieldSpec{"arrived_angle_leave_rad", openClosed(0.0, 0.1), "... and stays arrived until this far"}, c.arrived_angle_leave_rad);
  visit(FieldSpec{"arrived_speed_mps", openClosed(0.0, 0.1), "board_arrived slower than this"}, c.arrived_speed_mps);
  visit(FieldSpec{"arrived_speed_leave_mps", openClosed(0.0, 0.1), "... and stays arrived until this fast"}, c.arrived_speed_leave_mps);
  visit(FieldSpec{"target_timeout_s", openClosed(0.0, 5.0), "no target message for this long: stale, the board holds"}, c.target_timeout_s);
  visit(FieldSpec{"max_target_distance_m", openClosed(0.0, 1.6), "contact points farther from the base are rejected (the arm's reach: 1.4 m)"}, c.max_target_distance_m);
  visit(FieldSpec{"door_max_stiffness_N_per_m", openClosed(0.0, 5000.0), "a door target's spring at most this (and at most hold_stiffness_N_per_m / 19: 5 % felt error)"}, c.door_max_stiffness_N_per_m);
  visit(FieldSpec{"door_max_damping_Ns_per_m", openClosed(0.0, 1000.0), "a door target's damper at most this"}, c.door_max_damping_Ns_per_m);
  visit(FieldSpec{"door_virtual_mass_kg", openClosed(0.0, 5.0), "the door leaf as felt at the contact point"}, c.door_virtual_mass_kg);
  visit(FieldSpec{"door_contact_threshold_N", openClosed(0.0, 20.0), "f_perp that starts the door's swing"}, c.door_contact_threshold_N);
  visit(FieldSpec{"door_engage_distance_m", openClosed(0.0, 0.05), "a contact engages the door only with the board this close to the leaf"}, c.door_engage_distance_m);
  visit(FieldSpec{"door_max_angle_rad", openClosed(0.0, geometry::kPi / 2.0), "the door opens at most this far"}, c.door_max_angle_rad);
  visit(FieldSpec{"door_max_closing_speed_mps", openClosed(0.0, 0.5), "the door closer's speed limit"}, c.door_max_closing_speed_mps);
  visit(FieldSpec{"door_impact_damping_Ns_per_m", FieldRange{0.0, 500.0}, "extra door damping as the leaf leaves its frame (0: off)"}, c.door_impact_damping_Ns_per_m);
  visit(FieldSpec{"door_impact_damping_time_s", openClosed(0.0, 1.0), "its decay time constant"}, c.door_impact_damping_time_s);
  visit(FieldSpec{"door_swing_check_step_rad", openClosed(0.0, 0.2), "the swing's reachability is checked at this step"}, c.door_swing_check_step_rad);
  visit(FieldSpec{"door_min_swing_rad", openClosed(0.0, 0.1), "a door opens at least this far even where the map cuts it"}, c.door_min_swing_rad);
  visit(FieldSpec{"door_rest_angle_rad", openClosed(0.0, 0.1), "a released door this close to shut ..."}, c.door_rest_angle_rad);
  visit(FieldSpec{"door_rest_rate_rad_s", openClosed(0.0, 0.1), "... and this slow is shut again"}, c.door_rest_rate_rad_s);
  visit(FieldSpec{"door_impedance", FieldRange{0.0, 1.0, false, false}, "1: an engaged door under the hand is an impedance on the measured board (the estimate only in the bounded door_force_* loop); 0: an admittance driven by f_perp"}, c.door_impedance);
  visit(FieldSpec{"door_force_gain", FieldRange{0.0, 5.0}, "impedance door: gain of the leaf-normal force loop on f_perp - f_law (0: off)"}, c.door_force_gain);
  visit(FieldSpec{"door_force_limit_N", FieldRange{0.0, 20.0}, "... its correction at most this in size (the arm's friction and inertia it may cancel)"}, c.door_force_limit_N);
  visit(FieldSpec{"door_force_filter_s", FieldRange{0.0, 0.2}, "... on f_perp - f_law through a low-pass of this time constant (0: none)"}, c.door_force_filter_s);
  visit(FieldSpec{"door_friction_coulomb_Nm", FieldRange{0.0, 5.0}, "impedance door: motor Coulomb friction compensated, one per joint (at most the joint's true friction: passive); empty: none"}, c.door_friction_coulomb_Nm);
  visit(FieldSpec{"door_friction_speed_rad_s", openClosed(0.0, 1.0), "... ramping in up to this joint speed (no switching at rest)"}, c.door_friction_speed_rad_s);
  visit(FieldSpec{"map_margin_m", FieldRange{-kInf, 0.1}, "s-margin of the reachability lookup; < 0: the map's own"}, c.map_margin_m);
  visit(FieldSpec{"ssm_contact_speed_mps", openClosed(0.0, 0.25), "the board's speed toward the hand once contact is possible (ISO 10218-1's reduced speed 0.25 m/s at most)"}, c.ssm_contact_speed_mps);
  visit(FieldSpec{"ssm_reaction_time_s", FieldRange{0.0, 0.5}, "the controller's lag from a lower speed limit to a slower board"}, c.ssm_reaction_time_s);
  visit(FieldSpec{"ssm_decel_mps2", openClosed(0.0, 10.0), "the braking deceleration the approach speed limit plans with"}, c.ssm_decel_mps2);
  visit(FieldSpec{"ssm_hand_radius_m", FieldRange{0.0, 0.15}, "the hand as a ball about the palm centre"}, c.ssm_hand_radius_m);
  visit(FieldSpec{"ssm_tracking_margin_m", FieldRange{0.0, 0.2}, "the hand tracker's error, added to the hand"}, c.ssm_tracking_margin_m);
  visit(FieldSpec{"ssm_board_half_width_m", openClosed(0.0, 0.5), "the board's half width (panel x)"}, c.ssm_board_half_width_m);
  visit(FieldSpec{"ssm_board_half_height_m", openClosed(0.0, 0.5), "the board's half height (panel y)"}, c.ssm_board_half_height_m);
  visit(FieldSpec{"ssm_hand_timeout_s", openClosed(0.0, 0.5), "a hand measured longer ago than this is unknown"}, c.ssm_hand_timeout_s);
  visit(FieldSpec{"ssm_forearm_length_m", FieldRange{0.0, 0.6}, "the hand's ball swept this far toward the user (the forearm; 0: a ball)"}, c.ssm_forearm_length_m);
  visit(FieldSpec{"hand_first_brake", FieldRange{0.0, 1.0, false, false}, "1: a tracked hand that will reach the wall before the board stops the board (hand_braking.hpp); 0: off"}, c.hand_first_brake);
  visit(FieldSpec{"hand_first_margin_s", FieldRange{0.0, 1.0}, "... when it reaches the wall's plane this much before the board's reference arrives"}, c.hand_first_margin_s);
  visit(FieldSpec{"hand_first_min_speed_mps", openClosed(0.0, 2.0), "... moving toward the plane at least this fast (slower: not reaching)"}, c.hand_first_min_speed_mps);
  visit(FieldSpec{"hand_lost_hold_s", FieldRange{0.0, 10.0}, "a hand lost while the board was slowed for it: the board holds up to this long (or until the hand is back; 0: no hold)"}, c.hand_lost_hold_s);
  visit(FieldSpec{"path_lead_slow_m", openClosed(0.0, 0.05), "the path slows while the board lags it by more than this ..."}, c.path_lead_slow_m);
  visit(FieldSpec{"path_lead_stop_m", openClosed(0.0, 0.05), "... and stops at this lag (approach stiffness times it: the push on an obstacle)"}, c.path_lead_stop_m);
  visit(FieldSpec{"stall_window_s", openClosed(0.0, 0.5), "no progress to the goal for this long: stalled (issue 11: report within 0.5 s)"}, c.stall_window_s);
  visit(FieldSpec{"stall_progress_m", openClosed(0.0, 0.05), "progress: the distance to the goal shrinks by this"}, c.stall_progress_m);
  visit(FieldSpec{"stall_progress_rad", openClosed(0.0, 0.1), "... or the angle to the goal by this"}, c.stall_progress_rad);
  visit(FieldSpec{"stall_speed_mps", openClosed(0.0, 0.1), "a stalled board is slower than this"}, c.stall_speed_mps);
  visit(FieldSpec{"collision_threshold_N", openClosed(0.0, 100.0), "out of contact, the estimated force on the board (any direction) above this: a collision, the board stops"}, c.collision_threshold_N);
  visit(FieldSpec{"collision_threshold_moving_N", openClosed(0.0, 100.0), "the collision threshold while the reference moves"}, c.collision_threshold_moving_N);
  visit(FieldSpec{"collision_release_N", openClosed(0.0, 50.0), "a collision is over once the force stays below this ..."}, c.collision_release_N);
  visit(FieldSpec{"collision_resume_s", openClosed(0.0, 10.0), "... for this long (then the board goes on to its goal)"}, c.collision_resume_s);
  visit(FieldSpec{"collision_yield_N", openClosed(0.0, 140.0), "in a collision the board yields beyond this much of the approach spring"}, c.collision_yield_N);
  visit(FieldSpec{"collision_yield_Nm", openClosed(0.0, 50.0), "... and beyond this much of the rotational one"}, c.collision_yield_Nm);
  visit(FieldSpec{"observer.sample_frequency_Hz", FieldRange{100.0, 1000.0}, "momentum observer rate: must be 1 / tick_s"}, c.observer.sample_frequency_Hz);
  visit(FieldSpec{"observer.gain_per_s", openClosed(0.0, 1000.0), "observer bandwidth (gain times tick_s < 1)"}, c.observer.gain_per_s);
  visit(FieldSpec{"observer.onset_gain_per_s", closedOpen(0.0, 1000.0), "the onset channel's gain (0: off; times max_period_s < 1)"}, c.observer.onset_gain_per_s);
  visit(FieldSpec{"observer.filter_constant", closedOpen(0.0, 1.0), "KDL's low-pass on the measured torques"}, c.observer.filter_constant);
  visit(FieldSpec{"observer.pinv_eps", openClosed(0.0, 0.01), "SVD threshold of the Jacobian pseudo-inverse"}, c.observer.pinv_eps);
  visit(FieldSpec{"observer.pinv_max_iterations", FieldRange{1.0, 1000.0}, "SVD iterations"}, c.observer.pinv_max_iterations);
  visit(FieldSpec{"observer.g_Base_m_s2", FieldRange{-10.0, 10.0}, "gravity in the base frame (each component; 9.81 m/s^2 at most in size)"}, c.observer.g_Base_m_s2);
  visit(FieldSpec{"static_estimator.damp_below_sigma", openClosed(0.0, 1.0), "baseline pinv(J^T): singular values below this are damped"}, c.static_estimator.damp_below_sigma);
  visit(FieldSpec{"static_estimator.max_damping", openClosed(0.0, 1.0), "... growing to this at sigma = 0"}, c.static_estimator.max_damping);
  visit(FieldSpec{"motion.path", kFinite, "cylindrical (arcs round the base axis) or cartesian (straight chords)"}, c.motion.path);
  visit(FieldSpec{"motion.speed_mps", openClosed(0.0, 1.4), "path speed limit per coordinate of the panel centre (ISO/TS 15066 transient hand contact: 1.4 m/s)"}, c.motion.speed_mps);
  visit(FieldSpec{"motion.accel_mps2", openClosed(0.0, 20.0), "path acceleration limit"}, c.motion.accel_mps2);
  visit(FieldSpec{"motion.jerk_mps3", openClosed(0.0, 500.0), "path jerk limit"}, c.motion.jerk_mps3);
  visit(FieldSpec{"motion.yaw_rate_rad_s", openClosed(0.0, 3.14), "yaw rate limit (the wrist's 180 deg/s)"}, c.motion.yaw_rate_rad_s);
  visit(FieldSpec{"motion.yaw_accel_rad_s2", openClosed(0.0, 80.0), "yaw acceleration limit"}, c.motion.yaw_accel_rad_s2);
  visit(FieldSpec{"motion.yaw_jerk_rad_s3", openClosed(0.0, 800.0), "yaw jerk limit"}, c.motion.yaw_jerk_rad_s3);
  visit(FieldSpec{"motion.replan_tolerance_m", openClosed(0.0, 0.01), "goal moves smaller than this are ignored while moving"}, c.motion.replan_tolerance_m);
  visit(FieldSpec{"motion.replan_tolerance_rad", openClosed(0.0, 0.05), "goal turns smaller than this are ignored while moving"}, c.motion.replan_tolerance_rad);
  visit(FieldSpec{"motion.min_arc_radius_m", openClosed(0.0, 1.4), "cylindrical: the azimuth's limits are the arc's at the move's radius, at least this"}, c.motion.min_arc_radius_m);
}

// Every problem of the config, one line each, naming the parameter and its valid range;
// empty when valid. Each field's range (visitFields), then the relations between fields:
//   reference_joint_speed_fraction <= joint_speed_brake_fraction < velocity_limit_fraction,
//   reference_joint_speed_fraction < velocity_limit_fraction,
//   release_threshold_N < contact_threshold_N <= contact_threshold_moving_N,
//   contact_threshold_N < force_limit_N, release_threshold_N < door_contact_threshold_N,
//   arrived_*_m/_rad/_mps <= the matching arrived_*_leave_*,
//   observer.gain_per_s * tick_s < 1, observer.sample_frequency_Hz = 1 / tick_s,
//   tick_s <= late_period_s <= max_period_s, observer.gain_per_s * max_period_s < 1,
//   posture_q_rad empty or one value per joint, max_state_gap_s >= 2 tick_s,
//   door_max_stiffness_N_per_m <= hold_stiffness_N_per_m / 19, integral_limit_N < force_limit_N.
std::string validateControllerConfig(const ControllerConfig& config, int num_joints);

// "motion.path" values.
const char* toString(BoardPath path) noexcept;
// Throws std::invalid_argument naming the accepted words.
BoardPath boardPathFromString(std::string_view text);

// The benchmark's --set: the field called `name` (visitFields' name) set from `value`:
// a number ("2.5", "1e-3"), a whole number for int fields, a comma-separated list for vector
// fields ("0,0,-9.81"), "cylindrical"/"cartesian" for motion.path. Throws
// std::invalid_argument naming the field and the problem (unknown name: lists the known
// ones). Does not validate the result: validateControllerConfig does.
void setControllerConfigField(ControllerConfig& config, std::string_view name, std::string_view value);
// The double field called `name`, for callers that set numbers in place; throws std::invalid_argument like setControllerConfigField, and for a field that
// is not a double (say which it is).
double* controllerConfigNumber(ControllerConfig& config, std::string_view name);
// The field's value as setControllerConfigField reads it (for printing what was changed).
std::string controllerConfigFieldText(const ControllerConfig& config, std::string_view name);


// The keys a controller parameter file (launch_ros1/config/controller.yaml) may carry beside
// the fields: hwall_controller_node's own parameters (urdf_path, map_path, status_rate_hz).
// The node and the closed loop's YAML loader both refuse any other unknown key.
const std::vector<std::string>& controllerNodeOwnKeys();

}  // namespace hwall::control
