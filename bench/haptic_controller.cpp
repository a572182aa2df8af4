// The haptic controller on the simulated rig, in one process (hwall::sim::ClosedLoop: the DART
// rig of the demo, read from launch_ros1/config/sim.yaml by demo_rig.hpp, simulated user,
// HapticController with the demo's launch_ros1/config/controller.yaml, targets at 100 Hz, one tick of
// command delay). The rig's source and any field a run changes are printed ("# rig").
// The touch session and the door run twice in the same run: on the realistic rig (sim.yaml),
// whose figures are named real_* (real_hold_stiffness_n_per_m, real_contact_detect_ms, ...),
// and on the ideal rig (launch_ros1/config/sim_ideal.yaml), whose figures keep the names they
// had before issue 11 (hold_stiffness_n_per_m, ...); --real-only skips the ideal rig. The
// update() timings, the replay and the mass-error session are the realistic rig's.
// Three runs:
//
// 1. Touch session: a programmatic scenario (YAML text through the project's scenario parser)
//    of static-wall touches at reachable points in front of the robot: 5 wall yaws -30..30
//    deg, 4 heights, 3 in-plane offsets, 2 plane distances, in a shuffled order. Per touch
//    the user walks to a spot in front of the wall, turns to it, looks, reaches for the
//    contact point (the palm meets the board at the end of the reach), pushes along -n with a
//    ramp to 30 N, releases and lowers the hand. The target (wall yaw, contact point) is sent
//    from the start of the walk. Measured:
//    - tick_*_us: wall time of HapticController::update() per tick (steady_clock) over the
//      whole session, physics excluded; also its thread CPU time, and a replay of the
//      session's controller inputs into a fresh controller back to back (no physics between
//      the calls), which also counts heap allocations inside update(); tick_work_*_us: per
//      input the fastest of 5 such replays, the work without the machine's interference
//      (on this shared 2-core VM the wall p99 moves between 40 and 80 us from run to run,
//      the same binary alike);
//    - contact_detect_ms: controller onset (status().contact_time_s) minus the sim time at
//      which the TRUE normal force (the palm's force on the board from DART's contacts, along
//      -n of the true board normal) first passes contact_threshold_N;
//    - contact_speed_p99_mps: the board's true speed (DART panel frame) at that instant, and
//      the board's own speed the tick before the palm first touches it;
//    - colocation_mm: the true panel origin minus the target contact point at that instant;
//    - hold_stiffness_n_per_m: per touch, a least-squares line of true force against the
//      board's displacement along -n from its pose at the true onset, over the HOLD samples
//      with the true force >= 5 N (the ramp to 30 N and its plateau); deflection_mm_at_30n is
//      the mean displacement while the true force is within 1 N of 30 N.
//    The true force is judged through a 5-tick centred median (DART's contact flickers, see
//    kSmoothTicks). A SAFE_STOP is reset by the "operator" once the arm rests, so that one
//    trip does not end the session; the figures are printed over all touches and over the
//    clean ones (no SAFE_STOP in the touch's window).
// 2. The same kind of session (every third touch) on a rig whose link masses are off by up to
//    +-5 % (RigWorldConfig::random_link_mass_error = 0.05): colocation_mm_mass_error.
// 3. Door: a revolving door target (hinge, width, k 150 N/m, damping 5 N s/m) that the user
//    swings open with a push_door action (30 deg in 3 s, quasi-static). Per tick of the swing
//    the true normal force (through a +-10 ms triangular window, see kDoorHalfWindowTicks) is
//    compared with the door law k dx + b dx' evaluated on the TRUE board motion (dx = r * angle
//    of the panel origin about the hinge, dx' its rate), and with m ddx + b dx' + k dx (m the
//    controller's virtual door mass). --door-only runs this part alone.
//
//   build-*/bench/bench_haptic_controller [--touches N] [--trace] [--set FIELD=VALUE]...
//                                         [--tick-csv FILE] [--door-csv FILE] [--door-only]
//                                         [--palm STIFFNESS,DAMPING] [--rig FILE]
// --set changes a ControllerConfig field for an investigation and says so in the output; the
// figures that count are those of the demo's configuration (no --set).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/eval/touch_metrics.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/loop_recording.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/scenario.hpp"

// Heap allocations inside HapticController::update() (the project's rule: none per tick) are
// counted in the replay by interposing malloc and friends (glibc's own entry points do the
// work); counting is on only around the replayed update() calls.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::sim::ClosedLoop;
using hwall::sim::ClosedLoopConfig;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::TargetKind;

constexpr double kDeg = M_PI / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// iiwa_link_0 stands on the 0.84 m cart (docs/architecture.md); checked against the rig.
constexpr double kBaseHeight_m = 0.84;

// ---- statistics -------------------------------------------------------------------------

// Nearest-rank percentile (p in [0, 1]) of the finite values, the touch metrics' own.
using hwall::eval::percentile;
double maxOf(const std::vector<double>& v) { return percentile(v, 1.0); }
double minOf(const std::vector<double>& v) { return percentile(v, 0.0); }
std::size_t countFinite(const std::vector<double>& v) {
  return static_cast<std::size_t>(std::count_if(v.begin(), v.end(), [](double x) { return std::isfinite(x); }));
}

// ---- the user's scripts -----------------------------------------------------------------

Eigen::Vector3d normalOf(double yaw_rad) { return {std::cos(yaw_rad), std::sin(yaw_rad), 0.0}; }
Eigen::Vector3d worldOf(const Eigen::Vector3d& p_Base_m) { return p_Base_m + Eigen::Vector3d(0.0, 0.0, kBaseHeight_m); }

// How the simulated user touches a wall (printed with the results).
// --palm K,B: the simulated hand's drive stiffness (N/m) and damping (N s/m) instead of the
// scenario default (600, 40): how stiff a hand the door and the hold stay stable against.
std::string g_palm_yaml;

struct TouchScript {
  double stand_off_m = 0.45;     // pelvis in front of the contact point, along n
  double walk_speed_mps = 1.0;
  double turn_s = 0.3;
  double look_s = 0.4;
  double reach_s = 0.7;
  double reach_depth_m = 0.0;    // the reach aims this far behind the board surface
  double push_start_N = 0.0;
  double push_peak_N = 30.0;
  double push_ramp_s = 0.8;
  double push_plateau_s = 0.3;
  double push_max_travel_m = 0.05;
  double release_m = 0.12;
  double release_s = 0.4;
  double lower_s = 0.6;
  double first_stand_s = 1.0;    // the controller settles at the home pose first
};

struct Touch {
  int id = 0;
  double yaw_rad = 0.0;                    // wall yaw (a map sample here: no redirection)
  Eigen::Vector3d p_BaseContact_m = Eigen::Vector3d::Zero();
  // Timeline, from the parsed scenario.
  double target_s = 0.0;   // walk start: the VR side sends the target from here on
  double reach_s = 0.0;
  double release_s = 0.0;
  double end_s = 0.0;      // the next touch's walk start (or the scenario's end)
};

// The grid of touch points (base frame), reachable ones only, in a shuffled order.
std::vector<Touch> makeTouches(const hwall::map::ReachabilityLookup& map, int* unreachable) {
  const double yaws_deg[] = {-30.0, -15.0, 0.0, 15.0, 30.0};
  const double heights_m[] = {0.15, 0.30, 0.45, 0.60};  // base frame: 0.99 .. 1.44 m above the floor
  const double offsets_m[] = {-0.25, 0.0, 0.25};        // along the wall, t = (-sin g, cos g, 0)
  const double planes_m[] = {0.72, 0.82};               // distance of the wall plane from the base
  std::vector<Touch> touches;
  *unreachable = 0;
  int k = 0;
  for (double yaw_deg : yaws_deg) {
    for (double z : heights_m) {
      for (double s : offsets_m) {
        const double g = yaw_deg * kDeg;
        const double d = planes_m[k++ % 2];
        Touch t;
        t.yaw_rad = g;
        t.p_BaseContact_m = d * normalOf(g) + s * Eigen::Vector3d(-std::sin(g), std::cos(g), 0.0);
        t.p_BaseContact_m.z() = z;
        if (!map.lookup(g, t.p_BaseContact_m).reachable) {
          ++*unreachable;
          continue;
        }
        touches.push_back(t);
      }
    }
  }
  std::mt19937 rng(5);
  std::shuffle(touches.begin(), touches.end(), rng);
  for (std::size_t i = 0; i < touches.size(); ++i) touches[i].id = static_cast<int>(i);
  return touches;
}

std::string vec(const Eigen::Vector3d& v, int n = 3) {
  char buf[128];
  if (n == 2) std::snprintf(buf, sizeof buf, "[%.6f, %.6f]", v.x(), v.y());
  else std::snprintf(buf, sizeof buf, "[%.6f, %.6f, %.6f]", v.x(), v.y(), v.z());
  return buf;
}

// The touch session as scenario YAML (parsed by the project's parser, which validates it and
// fixes every action's timing); fills each touch's timeline.
hwall::sim::Scenario touchScenario(std::vector<Touch>& touches, const TouchScript& s) {
  std::ostringstream y;
  std::vector<int> walk_index, reach_index, release_index;
  const auto spot = [&](const Touch& t) { return Eigen::Vector3d(worldOf(t.p_BaseContact_m) + s.stand_off_m * normalOf(t.yaw_rad)); };
  const Eigen::Vector3d start = spot(touches.front());
  y << "name: bench_haptic_controller_touches\n" << g_palm_yaml;
  y << "start: {x_m: " << start.x() << ", y_m: " << start.y() << ", yaw_deg: " << (touches.front().yaw_rad / kDeg + 180.0)
    << "}\n";
  y << "actions:\n";
  int index = 0;
  y << "  - stand: {duration_s: " << s.first_stand_s << "}\n";
  ++index;
  for (const Touch& t : touches) {
    const Eigen::Vector3d n = normalOf(t.yaw_rad);
    const Eigen::Vector3d p_World = worldOf(t.p_BaseContact_m);
    walk_index.push_back(index++);
    y << "  - walk: {to: " << vec(spot(t), 2) << ", speed_mps: " << s.walk_speed_mps << "}\n";
    y << "  - turn: {yaw_deg: " << (t.yaw_rad / kDeg + 180.0) << ", duration_s: " << s.turn_s << "}\n";
    y << "  - look: {at: " << vec(p_World) << ", duration_s: " << s.look_s << "}\n";
    index += 2;
    reach_index.push_back(index++);
    y << "  - reach: {to: " << vec(p_World - s.reach_depth_m * n) << ", palm_normal: " << vec(-n)
      << ", duration_s: " << s.reach_s << "}\n";
    ++index;
    y << "  - push: {force_N: [[0.0, " << s.push_start_N << "], [" << s.push_ramp_s << ", " << s.push_peak_N << "], ["
      << s.push_ramp_s + s.push_plateau_s << ", " << s.push_peak_N << "]], direction: " << vec(-n)
      << ", max_travel_m: " << s.push_max_travel_m << "}\n";
    release_index.push_back(index++);
    y << "  - release: {distance_m: " << s.release_m << ", duration_s: " << s.release_s << "}\n";
    y << "  - lower: {duration_s: " << s.lower_s << "}\n";
    ++index;
  }
  hwall::sim::Scenario scenario = hwall::sim::parseScenarioString(y.str(), "bench_haptic_controller touches");
  for (std::size_t i = 0; i < touches.size(); ++i) {
    touches[i].target_s = scenario.actions[walk_index[i]].start_s;
    touches[i].reach_s = scenario.actions[reach_index[i]].start_s;
    touches[i].release_s = scenario.actions[release_index[i]].start_s;
    touches[i].end_s = i + 1 < touches.size() ? scenario.actions[walk_index[i + 1]].start_s : scenario.duration_s();
  }
  return scenario;
}

// ---- touch session ----------------------------------------------------------------------

struct TouchResult {
  // The figures both the benchmark and the session report compute: hwall::eval's
  // (touch_metrics.hpp, docs/session_report.md "Definitions") on the run's recording.
  hwall::eval::TouchMetrics metrics;
  // The benchmark's own, from DART's truth (the report has no true board pose).
  double first_touch_col_mm = kNaN;   // |true panel origin - contact point| when the palm first touches
  double first_touch_tilt_deg = kNaN; // angle between the true board normal and the wall's then
  Mode mode_at_onset = Mode::kIdle;   // the controller's mode when the true force passed the threshold
  int controller_onsets = 0;          // onsets the controller reported in this touch's window
  int false_contacts = 0;             // of them, before the palm first touched the board (DART's truth)
  double lead_s = kNaN;               // status().board_arrived held this long before the palm's first touch
  double ref_lead_s = kNaN;           // the reference stood at the contact point this long before it (path vs. convergence)
  double speed_before_mps = kNaN;     // DART panel frame speed the tick before the palm's first touch
  bool safe_stop = false;             // SAFE_STOP at some tick of this touch's window
  bool first_touch_seen = false;
};

// The session's controller inputs, to time update() again without the physics in between
// (replayControllerInputs): the start state, every tick's state and each target message.
struct RecordedInputs {
  hwall::control::RobotState initial;
  std::vector<hwall::control::RobotState> states;
  std::vector<std::pair<std::size_t, HapticTarget>> targets;  // (tick index, message before its update)
  std::vector<Eigen::VectorXd> tau_Nm;                          // the session's commands, to check the replay
  std::vector<std::size_t> resets;                              // operator resets after these ticks' updates
};
constexpr std::size_t kReplayTicks = 60000;  // the first minute of the session

struct SessionResult {
  RecordedInputs inputs;
  hwall::sim::LoopRecording recording;  // status every tick, truth, target messages
  hwall::eval::SessionMetrics metrics;  // hwall::eval on the recording
  std::vector<TouchResult> touches;     // per scripted touch (by target_id)
  std::vector<double> update_us;
  std::vector<double> update_cpu_us;
  std::vector<hwall::sim::TickCost> worst_ticks;  // the ticks of the largest CPU time, with their context
  double cpu_max_unswitched_us = 0.0;  // the largest CPU time of a tick not switched out
  bool fifo = false;                   // the controller's calls ran SCHED_FIFO
  int safe_stop_ticks = 0;
  int safe_stops = 0;         // entries into SAFE_STOP
  int resets = 0;             // operator resets
  int arm_moves = 0;          // the operator moved the arm back inside its limits
  int clamped_ticks = 0;
  int unexpected_modes = 0;   // ticks in UNREACHABLE (all targets are reachable)
  double board_speed_max_mps = 0.0;  // true board (panel origin) speed, whole session
  int false_onsets = 0;       // controller onsets before the reach of their touch started
  int collisions = 0;         // collision reactions (collision_reaction.hpp): none expected, nothing is in the way
  double sim_s = 0.0;
  double wall_s = 0.0;
};

HapticTarget wallTarget(const Touch& t) {
  HapticTarget target;
  target.kind = TargetKind::kStaticWall;
  target.target_id = static_cast<std::uint32_t>(t.id + 1);
  target.wall_yaw_rad = t.yaw_rad;
  target.sample_index = -1;
  target.p_BaseContact_m = t.p_BaseContact_m;
  return target;
}

void checkBaseHeight(const ClosedLoop& loop) {
  const Eigen::Vector3d p = loop.worldFromBase(Eigen::Vector3d::Zero());
  if ((p - Eigen::Vector3d(0.0, 0.0, kBaseHeight_m)).norm() > 1e-9) {
    throw std::runtime_error("bench_haptic_controller: iiwa_link_0 is not at (0, 0, 0.84) in the world; update kBaseHeight_m");
  }
}

// --trace: print every change of the controller's mode or fault (for investigations).
bool g_trace = false;
std::string g_door_csv;  // --door-csv FILE: the door swing's samples
int g_fifo_priority = 80;  // --no-fifo: 0
std::string g_tick_csv;  // --tick-csv FILE: the touch session's update() times
// --door-trace FILE: every tick of the (first) door run: the estimates against the truth and
// the board's acceleration along the door normal (the door's investigations).
std::string g_door_trace;

// --set NAME=VALUE: a ControllerConfig field changed for an investigation (printed; the
// demo's controller.yaml is what the figures are about).
std::vector<std::string> g_overrides;  // "name=value" as given

void traceStatus(const char* run, const ClosedLoop& loop, Mode last_mode, hwall::control::Fault& last_fault) {
  const hwall::control::ControllerStatus& st = loop.status();
  if (!g_trace || (st.mode == last_mode && st.fault == last_fault)) return;
  const hwall::sim::LoopTruth& truth = loop.truth();
  // The joint nearest its velocity limit (SAFE_STOP's most common cause).
  const Eigen::VectorXd ratio =
      loop.state().qdot_rad_s.cwiseAbs().cwiseQuotient(loop.model().limits().velocity_rad_s);
  Eigen::Index joint = 0;
  ratio.maxCoeff(&joint);
  // How much of the joint motion is self-motion (moves no joint of the board): qdot's part in
  // the Jacobian's null space.
  hwall::model::RobotData data(loop.model());
  const Eigen::MatrixXd J = hwall::model::tipJacobian(loop.model(), data, loop.state().q_rad);
  const Eigen::VectorXd& qdot = loop.state().qdot_rad_s;
  const Eigen::VectorXd qdot_task = J.completeOrthogonalDecomposition().solve(J * qdot);
  const Eigen::VectorXd qdot_null = qdot - qdot_task;
  // The joint nearest a position limit (the other SAFE_STOP cause), in degrees from it.
  const hwall::model::JointLimits& lim = loop.model().limits();
  const Eigen::VectorXd& q = loop.state().q_rad;
  const Eigen::VectorXd room = (q - lim.lower_rad).cwiseMin(lim.upper_rad - q);
  Eigen::Index near = 0;
  room.minCoeff(&near);
  std::printf("# trace %s t %.3f: %s -> %s, fault '%s', f_true %.2f N, f_est %.2f N, panel %s, board %.3f m/s, "
              "joint %d at %.0f %% of its velocity limit (its self-motion part %.2f rad/s of %.2f), "
              "joint %d %.1f deg inside a position limit (q %s deg)\n",
              run, truth.t_s, hwall::control::toString(last_mode), hwall::control::toString(st.mode),
              hwall::control::toString(st.fault), truth.f_perp_N, st.wrench.normal_force_N,
              vec(truth.X_BasePanel.translation()).c_str(), truth.v_BasePanel_mps.norm(), static_cast<int>(joint) + 1,
              100.0 * ratio[joint], qdot_null[joint], qdot[joint], static_cast<int>(near) + 1, room[near] / kDeg,
              vec(q / kDeg).c_str());
  last_fault = st.fault;
}

// The operator's reset (HapticController::resetFault) of a SAFE_STOP once the arm has been at
// rest (every joint below 0.02 rad/s) for 0.5 s, so that one trip does not end the session. If
// the controller refuses (the arm rests past a joint limit, which the simulated joints do not
// stop), the operator first moves the arm back to the rig's start posture.
void operatorReset(ClosedLoop& loop, double& still_since_s, int& resets, int& arm_moves) {
  if (loop.status().mode != Mode::kSafeStop || loop.state().qdot_rad_s.cwiseAbs().maxCoeff() >= 0.02) {
    still_since_s = kNaN;
    return;
  }
  if (!std::isfinite(still_since_s)) still_since_s = loop.time_s();
  if (loop.time_s() - still_since_s < 0.5) return;
  if (loop.resetFault()) {
    ++resets;
  } else {
    loop.moveArm(loop.rig().config().q0_rad);
    ++arm_moves;
  }
  still_since_s = kNaN;
}

SessionResult runTouchSession(const ClosedLoopConfig& config, std::vector<Touch> touches, const TouchScript& script) {
  SessionResult out;
  out.touches.resize(touches.size());
  hwall::sim::Scenario scenario = touchScenario(touches, script);
  ClosedLoopConfig cfg = config;
  cfg.expected_ticks = static_cast<std::size_t>(scenario.duration_s() / cfg.rig.time_step_s) + 16;
  const auto wall_begin = std::chrono::steady_clock::now();
  ClosedLoop loop(cfg, std::move(scenario));
  loop.streamTarget(HapticTarget{});  // the VR side sends "no target" at 100 Hz until it has one
  checkBaseHeight(loop);
  out.recording.reserve(cfg.expected_ticks);
  const std::vector<double>& samples_rad = loop.map().map().yaw_samples_rad;

  out.inputs.initial = loop.state();
  bool replay_open = true;
  out.inputs.states.reserve(kReplayTicks);
  out.inputs.tau_Nm.reserve(kReplayTicks);
  std::size_t ticks = 0;
  std::size_t current = 0;
  bool sent = false;
  double last_onset_s = loop.status().contact_time_s;
  double arrived_since_s = kNaN;
  double ref_since_s = kNaN;
  double speed_prev_mps = 0.0;
  Eigen::Vector3d ref_prev_m = loop.status().X_BasePanelRef.translation();
  Mode last_mode = loop.status().mode;
  hwall::control::Fault last_fault = loop.status().fault;
  double still_since_s = kNaN;
  bool last_collision = false;
  while (!loop.finished()) {
    // The VR side: the current touch's target from its walk on.
    while (current + 1 < touches.size() && loop.time_s() >= touches[current + 1].target_s - 1e-9) {
      ++current;
      sent = false;
    }
    if (!sent && loop.time_s() >= touches[current].target_s - 1e-9) {
      loop.streamTarget(wallTarget(touches[current]));
      sent = true;
    }
    loop.tick();
    out.recording.record(loop);
    if (replay_open && out.inputs.states.size() < kReplayTicks) {
      if (loop.targetSent()) out.inputs.targets.emplace_back(out.inputs.states.size(), loop.target());
      out.inputs.states.push_back(loop.state());
      out.inputs.tau_Nm.push_back(loop.torqueCommand_Nm());
    }
    const hwall::control::ControllerStatus& st = loop.status();
    const hwall::sim::LoopTruth& truth = loop.truth();
    if (st.mode == Mode::kSafeStop && last_mode != Mode::kSafeStop) ++out.safe_stops;
    if (st.collision && !last_collision) ++out.collisions;
    last_collision = st.collision;
    traceStatus("touches", loop, last_mode, last_fault);
    last_mode = st.mode;
    if (st.mode == Mode::kSafeStop) ++out.safe_stop_ticks;
    const int resets_before = out.resets;
    const int arm_moves_before = out.arm_moves;
    operatorReset(loop, still_since_s, out.resets, out.arm_moves);
    if (out.resets != resets_before && ticks < kReplayTicks) out.inputs.resets.push_back(ticks);
    // The replay cannot move the arm: it ends where the session's arm was moved.
    if (out.arm_moves != arm_moves_before) replay_open = false;
    if (st.mode == Mode::kUnreachable) ++out.unexpected_modes;
    out.board_speed_max_mps = std::max(out.board_speed_max_mps, truth.v_BasePanel_mps.norm());
    if (st.fault == hwall::control::Fault::kTorqueClamped) ++out.clamped_ticks;
    const double arrived_since_prev_s = arrived_since_s;
    const double ref_since_prev_s = ref_since_s;
    if ((st.X_BasePanelRef.translation() - touches[current].p_BaseContact_m).norm() < 5e-4) {
      if (!std::isfinite(ref_since_s)) ref_since_s = truth.t_s;
    } else {
      ref_since_s = kNaN;
    }
    if (st.board_arrived) {
      if (!std::isfinite(arrived_since_s)) arrived_since_s = truth.t_s;
    } else {
      arrived_since_s = kNaN;
    }
    if (sent) {
      const Touch& touch = touches[current];
      TouchResult& r = out.touches[current];
      if (st.mode == Mode::kSafeStop) r.safe_stop = true;
      if (st.contact_time_s != last_onset_s) {
        last_onset_s = st.contact_time_s;
        ++r.controller_onsets;
        if (st.contact_time_s < touch.reach_s) ++out.false_onsets;
        // Issue 11: a contact called while the palm has not touched the board (DART's truth) is
        // a false contact; what the board and its reference did then says why.
        if (!r.first_touch_seen && !truth.palm_on_board) {
          ++r.false_contacts;
          std::printf("# false contact: touch %zu at %.3f s (reach from %.3f s): mode %s, f_perp %.2f N, onset channel "
                      "%.2f N, reference %.1f mm/s, board (truth) %.1f mm/s, board (controller) %.1f mm/s, board arrived "
                      "%d, reference at the contact point for %.3f s\n",
                      current, st.contact_time_s, touch.reach_s, hwall::control::toString(st.mode),
                      st.wrench.normal_force_N, st.wrench.onset_normal_force_N,
                      1e3 * (st.X_BasePanelRef.translation() - ref_prev_m).norm() / loop.config().controller.tick_s,
                      1e3 * truth.v_BasePanel_mps.norm(), 1e3 * st.V_BasePanel.head<3>().norm(), st.board_arrived ? 1 : 0,
                      std::isfinite(ref_since_s) ? truth.t_s - ref_since_s : -1.0);
        }
      }
      // The palm's first touch of the board (DART's truth), judged as the board was the tick
      // before (the touch itself moves it).
      const double t = truth.t_s;
      if (!r.first_touch_seen && truth.palm_on_board && t >= touch.reach_s && t <= touch.end_s) {
        r.first_touch_seen = true;
        const Eigen::Vector3d n_target =
            normalOf(st.sample_index >= 0 ? samples_rad[static_cast<std::size_t>(st.sample_index)] : touch.yaw_rad);
        r.first_touch_col_mm = 1e3 * (truth.X_BasePanel.translation() - touch.p_BaseContact_m).norm();
        r.first_touch_tilt_deg = std::acos(std::clamp(truth.X_BasePanel.linear().col(2).dot(n_target), -1.0, 1.0)) / kDeg;
        r.lead_s = std::isfinite(arrived_since_prev_s) ? t - arrived_since_prev_s : kNaN;
        r.ref_lead_s = std::isfinite(ref_since_prev_s) ? t - ref_since_prev_s : kNaN;
        r.speed_before_mps = speed_prev_mps;
      }
    }
    speed_prev_mps = truth.v_BasePanel_mps.norm();
    ref_prev_m = loop.status().X_BasePanelRef.translation();
    ++ticks;
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  out.sim_s = loop.time_s();
  out.update_us = loop.updateDurations_us();
  out.update_cpu_us = loop.updateCpuTimes_us();
  out.worst_ticks = loop.worstTickCosts();
  out.cpu_max_unswitched_us = loop.maxUnswitchedCpu_us();
  out.fifo = loop.realtimeCallsGranted();
  // The touch figures: hwall::eval on the recording, as the session report computes them.
  out.metrics = hwall::eval::analyseSession(out.recording.series(), hwall::sim::metricsParamsFor(cfg.controller));
  const hwall::eval::StatusSeries& status = out.recording.series().status;
  for (const hwall::eval::TouchMetrics& m : out.metrics.touches) {
    // wallTarget: target_id = the touch's id + 1; a subset of the script (the mass-error
    // session's every third touch) keeps the ids, so find the touch by its id.
    const auto touch = std::find_if(touches.begin(), touches.end(),
                                    [&](const Touch& t) { return wallTarget(t).target_id == m.window.target_id; });
    if (touch == touches.end()) continue;
    TouchResult& r = out.touches[static_cast<std::size_t>(touch - touches.begin())];
    r.metrics = m;
    if (std::isfinite(m.threshold_crossed_s)) {
      const auto at = std::upper_bound(status.t_s.begin(), status.t_s.end(), m.threshold_crossed_s);
      if (at != status.t_s.begin()) r.mode_at_onset = static_cast<Mode>(status.mode[static_cast<std::size_t>(at - status.t_s.begin() - 1)]);
    }
  }
  return out;
}

constexpr int kReplayRepeats = 5;

// The recorded inputs fed to a fresh controller back to back (no physics, no simulated user
// between the calls): update()'s own cost without the cache and branch-predictor state that
// DART's step leaves behind. Returns the wall times; *max_diff_Nm is the largest difference
// from the session's torques (0: the replay did exactly the session's work); *allocations the
// heap allocations inside the update() calls, *allocating_ticks in how many calls.
std::vector<double> replayControllerInputs(const ClosedLoopConfig& config, const RecordedInputs& in,
                                           double* max_diff_Nm, std::size_t* allocations,
                                           std::size_t* allocating_ticks) {
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  hwall::control::HapticController controller(model, map, config.controller);
  controller.start(in.initial);
  std::vector<double> us;
  us.reserve(in.states.size());
  *max_diff_Nm = 0.0;
  *allocating_ticks = 0;
  const long allocations_at_start = g_allocations;
  std::size_t next = 0;
  std::size_t next_reset = 0;
  for (std::size_t k = 0; k < in.states.size(); ++k) {
    while (next < in.targets.size() && in.targets[next].first == k) {
      controller.setTarget(in.targets[next].second, in.states[k].t_s);
      ++next;
    }
    const long allocations_before = g_allocations;
    g_count_allocations = true;
    const auto begin = std::chrono::steady_clock::now();
    const Eigen::VectorXd& tau = controller.update(in.states[k]);
    const auto end = std::chrono::steady_clock::now();
    g_count_allocations = false;
    if (g_allocations != allocations_before) ++*allocating_ticks;
    us.push_back(std::chrono::duration<double, std::micro>(end - begin).count());
    *max_diff_Nm = std::max(*max_diff_Nm, (tau - in.tau_Nm[k]).cwiseAbs().maxCoeff());
    while (next_reset < in.resets.size() && in.resets[next_reset] == k) {
      controller.resetFault();
      ++next_reset;
    }
  }
  *allocations = static_cast<std::size_t>(g_allocations - allocations_at_start);
  return us;
}

// The session's inputs replayed with the caches emptied before every `stride`-th update (a
// 64 MB buffer written, larger than any L3 of this machine type: what another process running
// in mid-tick can do to the controller at worst), each such update's thread CPU time (its
// targets applied untimed, as in the other replays). The bound of a tick's work on this
// machine whatever the other tenants do to the caches; interrupts and a hypervisor's steal
// still add to it.
std::vector<double> coldCacheReplay_cpu_us(const ClosedLoopConfig& config, const RecordedInputs& in, std::size_t stride) {
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  hwall::control::HapticController controller(model, map, config.controller);
  controller.start(in.initial);
  std::vector<unsigned char> evict(64u << 20, 1);
  std::vector<double> cpu_us;
  std::size_t next = 0, next_reset = 0;
  for (std::size_t k = 0; k < in.states.size(); ++k) {
    while (next < in.targets.size() && in.targets[next].first == k) {
      controller.setTarget(in.targets[next].second, in.states[k].t_s);
      ++next;
    }
    const bool cold = k % stride == 0;
    if (cold) {
      for (std::size_t i = 0; i < evict.size(); i += 64) evict[i] = static_cast<unsigned char>(evict[i] + 1);
    }
    timespec a{}, b{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    controller.update(in.states[k]);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    if (cold) cpu_us.push_back(1e6 * static_cast<double>(b.tv_sec - a.tv_sec) + 1e-3 * static_cast<double>(b.tv_nsec - a.tv_nsec));
    while (next_reset < in.resets.size() && in.resets[next_reset] == k) {
      controller.resetFault();
      ++next_reset;
    }
  }
  return cpu_us;
}

// ---- door -------------------------------------------------------------------------------

struct DoorSettings {
  Eigen::Vector3d p_BaseContact_m{0.90, 0.15, 0.40};  // the closed door's contact point (yaw 0)
  Eigen::Vector3d p_BaseHinge_m{0.90, -0.25, 0.40};   // hinge 0.4 m to the user's left
  double width_m = 0.8;
  double stiffness_N_per_m = 150.0;
  double damping_Ns_per_m = 5.0;
  double sweep_rad = 30.0 * kDeg;  // the user's push_door sweep (+z opens it away from the user)
  double sweep_s = 3.0;
  double press_N = 8.0;            // the user's press along the palm normal during the sweep
};

struct DoorSample {
  double t_s, f_true_N, dx_m, dxdot_mps, dx_model_m, f_est_N;
};

struct DoorResult {
  hwall::sim::LoopRecording recording;  // status every tick, truth, target messages
  hwall::eval::TouchMetrics metrics;    // hwall::eval's figures of the door touch (the report's)
  hwall::eval::SessionMetrics session_metrics;
  std::vector<DoorSample> samples;   // the swing: push_door action, door engaged and in contact
  double max_angle_rad = 0.0;        // of the true board about the hinge
  double model_max_angle_rad = 0.0;  // of the controller's door state
  std::vector<double> update_us;
  std::vector<double> update_cpu_us;
  std::vector<hwall::sim::TickCost> worst_ticks;
  double cpu_max_unswitched_us = 0.0;
  bool fifo = false;
  double sim_s = 0.0;
  double wall_s = 0.0;
  int safe_stop_ticks = 0;
  int safe_stops = 0;
  double first_safe_stop_s = kNaN;
  double swing_begin_s = 0.0;
  double swing_end_s = 0.0;
  int resets = 0;
  int arm_moves = 0;
};

DoorResult runDoor(const ClosedLoopConfig& config, const DoorSettings& door, const TouchScript& s) {
  const Eigen::Vector3d n(1.0, 0.0, 0.0);  // closed door normal, toward the user (yaw 0)
  const Eigen::Vector3d p_World = worldOf(door.p_BaseContact_m);
  const Eigen::Vector3d spot = p_World + s.stand_off_m * n;
  const Eigen::Vector3d hinge_World = worldOf(door.p_BaseHinge_m);
  std::ostringstream y;
  y << "name: bench_haptic_controller_door\n" << g_palm_yaml;
  y << "start: {x_m: " << spot.x() + 0.6 << ", y_m: " << spot.y() << ", yaw_deg: 180}\n";
  y << "actions:\n";
  y << "  - stand: {duration_s: " << s.first_stand_s << "}\n";
  y << "  - walk: {to: " << vec(spot, 2) << ", speed_mps: " << s.walk_speed_mps << "}\n";
  y << "  - look: {at: " << vec(p_World) << ", duration_s: " << s.look_s << "}\n";
  y << "  - reach: {to: " << vec(p_World - s.reach_depth_m * n) << ", palm_normal: " << vec(-n)
    << ", duration_s: " << s.reach_s << "}\n";
  y << "  - push_door: {hinge: " << vec(hinge_World, 2) << ", sweep_deg: " << door.sweep_rad / kDeg
    << ", force_N: " << door.press_N << ", duration_s: " << door.sweep_s << "}\n";
  y << "  - release: {distance_m: " << s.release_m << ", duration_s: 0.5}\n";
  y << "  - lower: {duration_s: " << s.lower_s << "}\n";
  y << "  - stand: {duration_s: 0.5}\n";
  hwall::sim::Scenario scenario = hwall::sim::parseScenarioString(y.str(), "bench_haptic_controller door");
  const double swing_begin_s = scenario.actions[4].start_s;
  const double swing_end_s = scenario.actions[5].start_s;
  const double target_s = scenario.actions[1].start_s;

  HapticTarget target;
  target.kind = TargetKind::kDoor;
  target.target_id = 1000;
  target.wall_yaw_rad = 0.0;
  target.p_BaseContact_m = door.p_BaseContact_m;
  target.p_BaseHinge_m = door.p_BaseHinge_m;
  target.door_width_m = door.width_m;
  target.door_stiffness_N_per_m = door.stiffness_N_per_m;
  target.door_damping_Ns_per_m = door.damping_Ns_per_m;

  DoorResult out;
  out.swing_begin_s = swing_begin_s;
  out.swing_end_s = swing_end_s;
  ClosedLoopConfig cfg = config;
  cfg.expected_ticks = static_cast<std::size_t>(scenario.duration_s() / cfg.rig.time_step_s) + 16;
  const auto wall_begin = std::chrono::steady_clock::now();
  ClosedLoop loop(cfg, std::move(scenario));
  loop.streamTarget(HapticTarget{});  // the VR side sends "no target" at 100 Hz until it has one
  checkBaseHeight(loop);
  // Arc geometry: r0 from the hinge axis to the closed contact point (horizontal).
  Eigen::Vector3d r0 = door.p_BaseContact_m - door.p_BaseHinge_m;
  r0.z() = 0.0;
  const double radius_m = r0.norm();
  // The opening sense: the rotation about +z that moves the contact point along -n.
  const double sense = Eigen::Vector3d::UnitZ().cross(r0).dot(-n) > 0.0 ? 1.0 : -1.0;
  bool sent = false;
  Mode last_mode = loop.status().mode;
  hwall::control::Fault last_fault = loop.status().fault;
  double still_since_s = kNaN;
  std::FILE* trace = nullptr;
  if (!g_door_trace.empty()) {
    trace = std::fopen(g_door_trace.c_str(), "w");
    if (trace == nullptr) throw std::runtime_error("cannot write --door-trace file '" + g_door_trace + "'");
    g_door_trace.clear();  // the first door run only (the realistic rig's)
    std::fprintf(trace, "t_s,mode,in_contact,fault,door_angle_rad,door_dx_m,f_true_N,f_est_N,f_static_N,v_n_mps,a_n_mps2,"
                        "palm_on_board,ref_dx_m\n");
  }
  double v_n_previous_mps = 0.0;
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= target_s - 1e-9) {
      loop.streamTarget(target);
      sent = true;
    }
    loop.tick();
    out.recording.record(loop);
    const hwall::control::ControllerStatus& st = loop.status();
    const hwall::sim::LoopTruth& truth = loop.truth();
    if (st.mode == Mode::kSafeStop && last_mode != Mode::kSafeStop) {
      ++out.safe_stops;
      if (!std::isfinite(out.first_safe_stop_s)) out.first_safe_stop_s = truth.t_s;
    }
    traceStatus("door", loop, last_mode, last_fault);
    last_mode = st.mode;
    if (st.mode == Mode::kSafeStop) ++out.safe_stop_ticks;
    operatorReset(loop, still_since_s, out.resets, out.arm_moves);
    Eigen::Vector3d r = truth.X_BasePanel.translation() - door.p_BaseHinge_m;
    r.z() = 0.0;
    const double angle = sense * std::atan2(r0.cross(r).z(), r0.dot(r));
    if (trace != nullptr) {
      // Along the closed door's normal, into the board (-n): where the door moves the board.
      const double v_n_mps = -n.dot(truth.v_BasePanel_mps);
      const double a_n_mps2 = (v_n_mps - v_n_previous_mps) / cfg.rig.time_step_s;
      v_n_previous_mps = v_n_mps;
      std::fprintf(trace, "%.4f,%d,%d,%d,%.6f,%.6f,%.4f,%.4f,%.4f,%.5f,%.4f,%d,%.6f\n", truth.t_s,
                   static_cast<int>(st.mode), st.in_contact ? 1 : 0, static_cast<int>(st.fault), st.door_angle_rad,
                   st.door_displacement_m, truth.f_perp_N, st.wrench.valid ? st.wrench.normal_force_N : kNaN,
                   st.wrench_static.normal_force_N, v_n_mps, a_n_mps2, truth.palm_on_board ? 1 : 0,
                   -n.dot(st.X_BasePanelRef.translation() - door.p_BaseContact_m));
    }
    out.max_angle_rad = std::max(out.max_angle_rad, angle);
    out.model_max_angle_rad = std::max(out.model_max_angle_rad, st.door_angle_rad);
    if (truth.t_s < swing_begin_s || truth.t_s > swing_end_s) continue;
    if (!(st.mode == Mode::kDoor && st.in_contact)) continue;
    // Tangential speed of the contact point in the opening sense.
    const Eigen::Vector3d tangent = sense * Eigen::Vector3d::UnitZ().cross(r).normalized();
    DoorSample sample;
    sample.t_s = truth.t_s;
    sample.f_true_N = truth.f_perp_N;
    sample.dx_m = radius_m * angle;
    sample.dxdot_mps = tangent.dot(truth.v_BasePanel_mps) * radius_m / r.norm();
    sample.dx_model_m = st.door_displacement_m;
    sample.f_est_N = st.wrench.normal_force_N;
    out.samples.push_back(sample);
  }
  if (trace != nullptr) std::fclose(trace);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  out.sim_s = loop.time_s();
  out.update_us = loop.updateDurations_us();
  out.update_cpu_us = loop.updateCpuTimes_us();
  out.worst_ticks = loop.worstTickCosts();
  out.cpu_max_unswitched_us = loop.maxUnswitchedCpu_us();
  out.fifo = loop.realtimeCallsGranted();
  out.session_metrics = hwall::eval::analyseSession(out.recording.series(), hwall::sim::metricsParamsFor(cfg.controller));
  for (const hwall::eval::TouchMetrics& m : out.session_metrics.touches)
    if (m.window.target_id == target.target_id) out.metrics = m;
  return out;
}

// ---- printing ---------------------------------------------------------------------------

// The machine's load (the tick times are wall times on a shared machine).
void printLoadAverage(const char* when) {
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  double one = 0.0, five = 0.0;
  if (f != nullptr && std::fscanf(f, "%lf %lf", &one, &five) == 2) {
    std::printf("# load average %s: %.2f (1 min), %.2f (5 min)\n", when, one, five);
  }
  if (f != nullptr) std::fclose(f);
}

void printConfig(const hwall::control::ControllerConfig& c, const hwall::sim::RigWorldConfig& rig, bool modified) {
  std::printf("# controller: %s: contact_threshold_N %.2f, release_threshold_N %.2f, release_time_s %.3f, "
              "velocity_limit_fraction %.2f\n",
              modified ? "MODIFIED ControllerConfig (see above; NOT the demo's controller.yaml)"
                       : "the demo's launch_ros1/config/controller.yaml (unchanged)",
              c.contact_threshold_N, c.release_threshold_N, c.release_time_s, c.velocity_limit_fraction);
  std::printf("#   approach K %.0f N/m, %.0f N m/rad; hold K %.0f N/m, %.0f N m/rad; damping ratio %.2f on %.1f kg / "
              "%.2f kg m^2; integral %.1f /s (limit %.0f N)\n",
              c.approach_stiffness_N_per_m, c.approach_rot_stiffness_Nm_per_rad, c.hold_stiffness_N_per_m,
              c.hold_rot_stiffness_Nm_per_rad, c.damping_ratio, c.effective_mass_kg, c.effective_inertia_kg_m2,
              c.integral_gain_per_s, c.integral_limit_N);
  std::printf("#   observer gain %.0f /s, filter %.2f; motion limits %.2f m/s, %.1f m/s^2, %.0f m/s^3, %.2f rad/s\n",
              c.observer.gain_per_s, c.observer.filter_constant, c.motion.speed_mps, c.motion.accel_mps2,
              c.motion.jerk_mps3, c.motion.yaw_rate_rad_s);
  hwall::bench::printRig("touch session and door", rig);
}

void printTouchTable(const std::vector<Touch>& touches, const SessionResult& res) {
  std::printf("# per touch (hwall::eval's definitions, docs/session_report.md, unless DART is named): lead_s = board_arrived "
              "before the palm's first touch (ref_s: the reference at the contact point before it); v0 = DART board speed "
              "the tick before it; mode_at_onset: the controller's mode when the true force (5-tick median) passed the "
              "threshold; detect (controller onset - that crossing); v (status board speed, last status before the true "
              "contact onset); col_n / col_t / col (board centre - contact point then: along n_ref, in-plane, 3-D); col1st, "
              "tilt1st (DART: 3-D distance and board normal vs. the wall's at the first touch); k (1 / slope of the "
              "deflection n_ref.(p_ref - p) on the true force, still HOLD samples), defl (deflection at the peak force), "
              "f_peak (median-filtered); onsets (controller's, this touch)\n");
  std::printf("#  id yaw_deg  x_m    y_m    z_m   lead_s  ref_s v0_mm_s mode_at_onset detect_ms v_mm_s col_n_mm col_t_mm "
              "col_mm col1st_mm tilt1st_deg k_N_per_m defl_mm f_peak_N onsets safe_stop\n");
  for (std::size_t i = 0; i < touches.size(); ++i) {
    const Touch& t = touches[i];
    const TouchResult& r = res.touches[i];
    const hwall::eval::TouchMetrics& m = r.metrics;
    std::printf("# %3d %6.1f %6.3f %6.3f %6.3f %7.3f %6.3f %7.2f %-11s %8.2f %7.2f %8.3f %8.3f %6.3f %8.3f %11.2f %9.0f %6.3f %7.1f %3d %s\n",
                t.id, t.yaw_rad / kDeg, t.p_BaseContact_m.x(), t.p_BaseContact_m.y(), t.p_BaseContact_m.z(), r.lead_s, r.ref_lead_s,
                1e3 * r.speed_before_mps, hwall::control::toString(r.mode_at_onset), m.detection_delay_ms,
                1e3 * m.contact_speed_mps, m.colocation_normal_mm, m.colocation_inplane_mm, m.colocation_mm, r.first_touch_col_mm,
                r.first_touch_tilt_deg, m.stiffness_N_per_m, m.deflection_mm, m.peak_force_true_N, r.controller_onsets,
                r.safe_stop ? "yes" : "no");
  }
}

template <typename F>
std::vector<double> collect(const SessionResult& res, F f) {
  std::vector<double> v;
  for (const TouchResult& r : res.touches) v.push_back(f(r));
  return v;
}

// Where tick_cpu_max came from: the tick's context and what its thread met meanwhile.
template <typename Run>
void printWorstTick(const char* prefix, const Run& run) {
  const std::vector<hwall::sim::TickCost>& worst = run.worst_ticks;
  if (worst.empty()) return;
  std::printf("# %sthe controller's calls ran %s\n", prefix,
              run.fifo ? "SCHED_FIFO 80 (as the node's control thread; only interrupts and higher real-time threads preempt them)"
                       : "SCHED_OTHER (--no-fifo, or SCHED_FIFO refused: other processes may preempt a tick)");
  std::printf("%stick_cpu_max_unswitched_us: %.2f   (the largest CPU time of a tick whose thread was not switched out)\n",
              prefix, run.cpu_max_unswitched_us);
  int preempted = 0, faulted = 0, applying = 0, switching = 0, mode_change = 0, gaps = 0;
  for (const hwall::sim::TickCost& w : worst) {
    preempted += w.involuntary_switches > 0;
    faulted += w.minor_faults + w.major_faults > 0;
    applying += w.targets_applied > 0;
    switching += w.target_changed;
    mode_change += w.mode_before != w.mode_after;
    gaps += w.gap;
  }
  std::printf("# %sthe %zu ticks of the largest CPU time (%.1f .. %.1f us): %d preempted (involuntary context switch), %d "
              "with a page fault, %d applied a target (%d a new one), %d changed mode, %d a gap\n",
              prefix, worst.size(), worst.back().cpu_us, worst.front().cpu_us, preempted, faulted, applying, switching,
              mode_change, gaps);
  for (std::size_t i = 0; i < std::min<std::size_t>(worst.size(), 5); ++i) {
  const hwall::sim::TickCost& c = worst[i];
  std::printf("# %stick_cpu #%zu at tick %ld, t %.3f s: %.2f us CPU (%.2f of it applyTarget, %d target(s)%s), %.2f us "
              "wall; %ld minor / %ld major page faults, %ld voluntary / %ld involuntary context switches; mode %s -> %s%s\n",
              prefix, i + 1, c.tick, c.t_s, c.cpu_us, c.apply_cpu_us, c.targets_applied, c.target_changed ? ", a new one" : "",
              c.wall_us, c.minor_faults, c.major_faults, c.voluntary_switches, c.involuntary_switches,
              hwall::control::toString(c.mode_before), hwall::control::toString(c.mode_after),
              c.gap ? "; a gap (observer restart)" : "");
  }
}

void printTicks(const char* prefix, const std::vector<double>& us, const std::vector<double>& cpu_us) {
  std::printf("%stick_p50_us: %.2f\n", prefix, percentile(us, 0.50));
  std::printf("%stick_p99_us: %.2f   (wall time, steady_clock)\n", prefix, percentile(us, 0.99));
  std::printf("%stick_max_us: %.2f\n", prefix, maxOf(us));
  std::printf("%stick_cpu_p50_us: %.2f\n", prefix, percentile(cpu_us, 0.50));
  std::printf("%stick_cpu_p99_us: %.2f   (thread CPU time: without preemption by other processes)\n", prefix,
              percentile(cpu_us, 0.99));
  std::printf("%stick_cpu_max_us: %.2f\n", prefix, maxOf(cpu_us));
}

// The touch figures of a session, over all touches or only the clean ones (no SAFE_STOP in
// the touch's window); `suffix` goes on every name. The per-touch values are hwall::eval's
// (the session report's); percentiles are nearest-rank (hwall::eval::percentile).
void printTouchFigures(const SessionResult& run, const char* prefix, const char* suffix, bool clean_only) {
  using hwall::eval::percentile;
  SessionResult sel;
  for (const TouchResult& r : run.touches) {
    if (!clean_only || !r.safe_stop) sel.touches.push_back(r);
  }
  const char* x = suffix;
  const std::vector<double> onset = collect(sel, [](const TouchResult& r) { return r.metrics.threshold_crossed_s; });
  const std::vector<double> first = collect(sel, [](const TouchResult& r) { return r.metrics.contact_onset_s; });
  std::printf("%stouches%s: %zu; palm touched the board in %zu, true force passed the threshold in %zu\n", prefix, x,
              sel.touches.size(), countFinite(first), countFinite(onset));
  if (!clean_only) std::printf("%sboard_speed_max_mps%s: %.3f   (true board, whole session)\n", prefix, x, run.board_speed_max_mps);
  const std::vector<double> lead = collect(sel, [](const TouchResult& r) { return r.lead_s; });
  std::printf("%sboard_arrived_before_hand%s: %zu of %zu   (status().board_arrived before the palm's first touch; min lead "
              "%.3f s, p50 %.3f s)\n",
              prefix, x, countFinite(lead), countFinite(first), minOf(lead), percentile(lead, 0.5));

  const std::vector<double> detect = collect(sel, [](const TouchResult& r) { return r.metrics.detection_delay_ms; });
  const std::size_t early = static_cast<std::size_t>(std::count_if(detect.begin(), detect.end(), [](double d) { return d < 0.0; }));
  std::printf("%scontact_detect_p50_ms%s: %.2f   (%zu touches detected; %zu of them before the hand or before any true "
              "force passed the threshold: a false contact)\n",
              prefix, x, percentile(detect, 0.50), countFinite(detect), early);
  int false_contacts = 0;
  for (const TouchResult& r : sel.touches) false_contacts += r.false_contacts;
  std::printf("%sfalse_contacts%s: %d   (controller onsets while the palm had not yet touched the board, DART's truth; "
              "target 0)\n", prefix, x, false_contacts);
  std::printf("%scontact_detect_p99_ms%s: %.2f\n", prefix, x, percentile(detect, 0.99));
  std::printf("%scontact_detect_ms%s: %.2f   (max over touches: controller onset - first truth sample whose 5-sample median "
              "is >= the threshold, or - the raw force's crossing when the palm's impact was detected first)\n",
              prefix, x, maxOf(detect));

  const std::vector<double> speed = collect(sel, [](const TouchResult& r) { return r.metrics.contact_speed_mps; });
  const std::vector<double> speed0 = collect(sel, [](const TouchResult& r) { return r.speed_before_mps; });
  std::printf("%scontact_speed_p50_mps%s: %.4f\n", prefix, x, percentile(speed, 0.50));
  std::printf("%scontact_speed_max_mps%s: %.4f\n", prefix, x, maxOf(speed));
  std::printf("%sboard_speed_before_touch_p99_mps%s: %.4f   (DART, the tick before the palm's first touch)\n", prefix, x,
              percentile(speed0, 0.99));
  std::printf("%scontact_speed_p99_mps%s: %.4f   (status board speed in the last status before the true contact onset, "
              "p99 over touches)\n", prefix, x, percentile(speed, 0.99));

  const std::vector<double> k = collect(sel, [](const TouchResult& r) { return r.metrics.stiffness_N_per_m; });
  const std::vector<double> defl = collect(sel, [](const TouchResult& r) { return r.metrics.deflection_mm; });
  std::printf("%shold_stiffness_p50_n_per_m%s: %.0f\n", prefix, x, percentile(k, 0.5));
  std::printf("%shold_stiffness_n_per_m%s: %.0f   (min over %zu touches' fits: 1 / slope of n_ref.(p_ref - p) on the true "
              "force, HOLD, board still)\n", prefix, x, minOf(k), countFinite(k));
  std::printf("%sdeflection_mm_at_30n_p50%s: %.3f\n", prefix, x, percentile(defl, 0.5));
  std::printf("%sdeflection_mm_at_30n%s: %.3f   (max over touches: n_ref.(p_ref - p) at the status of the peak true force, "
              "the 30 N plateau)\n", prefix, x, maxOf(defl));

  const std::vector<double> col_n = collect(sel, [](const TouchResult& r) { return std::abs(r.metrics.colocation_normal_mm); });
  const std::vector<double> col_t = collect(sel, [](const TouchResult& r) { return r.metrics.colocation_inplane_mm; });
  const std::vector<double> col = collect(sel, [](const TouchResult& r) { return r.metrics.colocation_mm; });
  const std::vector<double> col1 = collect(sel, [](const TouchResult& r) { return r.first_touch_col_mm; });
  std::printf("%scolocation_normal_max_mm%s: %.3f   (|n_ref . (p_panel - p_contact)| before the true contact onset)\n", prefix, x,
              maxOf(col_n));
  std::printf("%scolocation_inplane_max_mm%s: %.3f\n", prefix, x, maxOf(col_t));
  std::printf("%scolocation_p50_mm%s: %.3f\n", prefix, x, percentile(col, 0.50));
  std::printf("%scolocation_p99_mm%s: %.3f\n", prefix, x, percentile(col, 0.99));
  std::printf("%scolocation_first_touch_max_mm%s: %.3f   (DART, 3-D, when the palm first touches)\n", prefix, x, maxOf(col1));
  const std::vector<double> tilt1 = collect(sel, [](const TouchResult& r) { return r.first_touch_tilt_deg; });
  std::printf("%stilt_first_touch_deg%s: p50 %.2f, max %.2f   (the board normal against the wall's, when the palm first touches)\n", prefix, x,
              percentile(tilt1, 0.5), maxOf(tilt1));
  std::printf("%scolocation_mm%s: %.3f   (max over touches, 3-D, board centre (status) - contact point, the last status "
              "before the true contact onset)\n", prefix, x, maxOf(col));
}

void writeDoorCsv(const std::string& path, const std::vector<DoorSample>& samples) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write --door-csv file '" + path + "'");
  std::fprintf(f, "t_s,f_true_N,dx_m,dxdot_mps,dx_model_m,f_est_N\n");
  for (const DoorSample& d : samples)
    std::fprintf(f, "%.4f,%.4f,%.6f,%.6f,%.6f,%.4f\n", d.t_s, d.f_true_N, d.dx_m, d.dxdot_mps, d.dx_model_m, d.f_est_N);
  std::fclose(f);
}

// The door run's settings and outcome, and its samples into --door-csv if asked.
void printDoorRun(const DoorSettings& door, const DoorResult& door_run) {
  std::printf("# door: contact %s, hinge %s (base), width %.2f m, k %.0f N/m, b %.1f N s/m, user push_door %.0f deg "
              "in %.1f s pressing %.0f N; %.1f s sim in %.1f s wall; %d SAFE_STOPs (first at %.3f s; swing %.3f..%.3f s)\n",
              vec(door.p_BaseContact_m).c_str(), vec(door.p_BaseHinge_m).c_str(), door.width_m,
              door.stiffness_N_per_m, door.damping_Ns_per_m, door.sweep_rad / kDeg, door.sweep_s, door.press_N,
              door_run.sim_s, door_run.wall_s, door_run.safe_stops, door_run.first_safe_stop_s,
              door_run.swing_begin_s, door_run.swing_end_s);
  if (!g_door_csv.empty()) writeDoorCsv(g_door_csv, door_run.samples);
}

// The door's true force is judged through a triangular window of 2 * kDoorHalfWindowTicks + 1
// ticks (two centred 11-tick means in cascade, +-10 ms). DART's palm-board contact flickers: a
// contact point drops out for a step or two and comes back with the force it missed (17, 17,
// 0, 46 N around 20 N). A mean keeps that impulse, where a 5-tick median reads up to 3 N off;
// and the triangle's small weights at its ends keep an event that the window only half covers
// from moving the result by more than 0.5 N (a flat 11-tick mean: 2.4 N; see
// test_session_report.py, whose report uses the same window).
constexpr std::size_t kDoorHalfWindowTicks = 10;

// Triangular-window means of `values` (per sample; NaN where the window is not complete or
// the samples are not contiguous in time).
std::vector<double> triangularMeans(const std::vector<DoorSample>& ds, double DoorSample::*field, double tick_s) {
  std::vector<double> out(ds.size(), kNaN);
  const std::size_t h = kDoorHalfWindowTicks;
  for (std::size_t i = h; i + h < ds.size(); ++i) {
    if (ds[i + h].t_s - ds[i - h].t_s > (2 * h + 0.5) * tick_s) continue;
    double sum = 0.0, weights = 0.0;
    for (std::size_t j = i - h; j <= i + h; ++j) {
      const double w = static_cast<double>(h + 1) - std::abs(static_cast<double>(j) - static_cast<double>(i));
      sum += w * (ds[j].*field);
      weights += w;
    }
    out[i] = sum / weights;
  }
  return out;
}

// Door: error of the true force against the door law on the true board motion (DART, the
// benchmark's own), then the session report's door figures (hwall::eval). The law is
// the one the target gives, k dx + b dx'; the door also has the controller's virtual mass m
// (door_virtual_mass_kg), so the error is printed against m ddx + b dx' + k dx too: the two
// differ where the door accelerates (a tap, the door swinging back into the hand).
void printDoorFigures(const char* prefix, const DoorSettings& door, const DoorResult& door_run, const ClosedLoopConfig& config) {
  const double dt_s = config.rig.time_step_s;
  const std::vector<DoorSample>& ds = door_run.samples;
  const std::vector<double> f_N = triangularMeans(ds, &DoorSample::f_true_N, dt_s);
  const std::vector<double> v_mps = triangularMeans(ds, &DoorSample::dxdot_mps, dt_s);
  const double k = door.stiffness_N_per_m, b = door.damping_Ns_per_m, m = config.controller.door_virtual_mass_kg;
  std::vector<double> rel_kb, rel_k, abs_kb_low, rel_model, rel_raw, rel_mass, abs_mass_low, of_tolerance;
  double f_max = 0.0;
  for (std::size_t i = 1; i + 1 < ds.size(); ++i) {
    if (!std::isfinite(f_N[i])) continue;
    const DoorSample& s = ds[i];
    const double kdx = k * s.dx_m;
    const double law = kdx + b * s.dxdot_mps;
    f_max = std::max(f_max, f_N[i]);
    of_tolerance.push_back(std::abs(f_N[i] - law) / std::max(0.05 * kdx, 0.5));
    const bool accel_known = std::isfinite(v_mps[i - 1]) && std::isfinite(v_mps[i + 1]);
    const double law_mass = accel_known ? law + m * (v_mps[i + 1] - v_mps[i - 1]) / (2.0 * dt_s) : kNaN;
    if (kdx >= 10.0) {
      rel_kb.push_back(100.0 * std::abs(f_N[i] - law) / kdx);
      rel_k.push_back(100.0 * std::abs(f_N[i] - kdx) / kdx);
      rel_raw.push_back(100.0 * std::abs(s.f_true_N - law) / kdx);
      if (accel_known) rel_mass.push_back(100.0 * std::abs(f_N[i] - law_mass) / kdx);
    } else {
      abs_kb_low.push_back(std::abs(f_N[i] - law));
      if (accel_known) abs_mass_low.push_back(std::abs(f_N[i] - law_mass));
    }
    const double kdx_model = k * s.dx_model_m;
    if (kdx_model >= 10.0) rel_model.push_back(100.0 * std::abs(f_N[i] - kdx_model - b * s.dxdot_mps) / kdx_model);
  }
  std::printf("%sdoor_swing_samples: %zu (k*dx >= 10 N: %zu)\n", prefix, door_run.samples.size(), rel_kb.size());
  std::printf("%sdoor_max_angle_deg: %.1f   (true board; controller's door state %.1f)\n", prefix, door_run.max_angle_rad / kDeg,
              door_run.model_max_angle_rad / kDeg);
  std::printf("%sdoor_peak_force_n: %.2f\n", prefix, f_max);
  std::printf("%sdoor_force_error_p95_pct: %.2f   (|f_true - (k dx + b dx')| / (k dx), k dx >= 10 N)\n", prefix, percentile(rel_kb, 0.95));
  std::printf("%sdoor_force_error_k_only_max_pct: %.2f   (against k dx alone)\n", prefix, maxOf(rel_k));
  std::printf("%sdoor_force_error_raw_max_pct: %.2f   (per-tick true force, contact flicker included)\n", prefix, maxOf(rel_raw));
  std::printf("%sdoor_force_error_model_state_max_pct: %.2f   (dx from the controller's door state, not the true board)\n", prefix,
              maxOf(rel_model));
  std::printf("%sdoor_force_error_low_p95_n: %.3f   (absolute, k dx < 10 N)\n", prefix, percentile(abs_kb_low, 0.95));
  std::printf("%sdoor_force_error_low_max_n: %.3f\n", prefix, maxOf(abs_kb_low));
  std::printf("%sdoor_force_error_with_mass_max_pct: %.2f   (against m ddx + b dx' + k dx, m = %.2f kg, k dx >= 10 N)\n", prefix,
              maxOf(rel_mass), m);
  std::printf("%sdoor_force_error_with_mass_low_p95_n: %.3f   (k dx < 10 N)\n", prefix, percentile(abs_mass_low, 0.95));
  std::printf("%sdoor_force_error_with_mass_low_max_n: %.3f\n", prefix, maxOf(abs_mass_low));
  std::printf("%sdoor_force_error_true_board_max_pct: %.2f   (DART: max over the scripted swing, k dx >= 10 N, against k dx "
              "+ b dx' on the true board)\n", prefix,
              maxOf(rel_kb));
  std::printf("%sdoor_force_error_true_board_of_tolerance: %.2f   (DART: max over the swing of |f_true - (k dx + b dx')| / "
              "max(5 %% of k dx, 0.5 N): <= 1 is within the target)\n", prefix,
              maxOf(of_tolerance));
  // The door figures of the session report (hwall::eval on the run's recording): dx the
  // controller's door state, the swing its DOOR statuses in true contact with dx > 1 mm and
  // not closing, the true force through the same +-10 ms triangle.
  const hwall::eval::TouchMetrics& e = door_run.metrics;
  std::printf("%sdoor_force_error_max_n: %.3f   (max |f_true - (k dx + b dx')| over the swing, the report's definition)\n", prefix,
              e.door_error_max_N);
  std::printf("%sdoor_force_error_pct: %.2f   (that error in %% of k dx where 5 %% of k dx > 0.5 N, max over the swing)\n", prefix,
              e.door_error_pct);
  std::printf("%sdoor_within_tolerance: %d   (1: within 5 %% of k dx or 0.5 N at every swing status)\n", prefix,
              e.door_within_tolerance);
}

// --recording DIR: the run's recording in the report's columns (LoopRecording::writeCsv)
// and, in figures.json, the hwall::eval figures the benchmark printed, at full precision: the
// session report must compute the same from the same recording
// (tests/python/test_session_report.py).
std::string g_recording_dir;
std::string g_rig_file;  // --rig FILE: a variant of sim.yaml (printed field by field)
bool g_real_only = false;  // --real-only: skip the ideal rig's runs (investigations)
// The default --touches: the grid's first touches (shuffled) on each of the two rigs; the whole
// grid (--touches 0) takes twice as long.
constexpr int kDefaultTouches = 30;

std::string jsonNumber(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void writeRecording(const std::string& dir, const hwall::sim::LoopRecording& recording,
                    const hwall::eval::SessionMetrics& metrics, const hwall::control::ControllerConfig& controller) {
  recording.writeCsv(dir);
  const std::string path = dir + "/figures.json";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write --recording file '" + path + "'");
  std::fprintf(f, "{\"contact_threshold_n\": %s,\n", jsonNumber(controller.contact_threshold_N).c_str());
  std::fprintf(f, " \"contact_speed_p99_mps\": %s, \"detection_delay_max_ms\": %s,\n",
               jsonNumber(metrics.contact_speed_p99_mps).c_str(), jsonNumber(metrics.detection_delay_max_ms).c_str());
  std::fprintf(f, " \"force_rms_observer_n\": %s, \"force_rms_static_n\": %s, \"quasi_static_samples\": %d,\n",
               jsonNumber(metrics.force_rms_observer_N).c_str(), jsonNumber(metrics.force_rms_static_N).c_str(),
               metrics.quasi_static_samples);
  std::fprintf(f, " \"touches\": [");
  for (std::size_t i = 0; i < metrics.touches.size(); ++i) {
    const hwall::eval::TouchMetrics& m = metrics.touches[i];
    const std::pair<const char*, double> figures[] = {
        {"t_begin_s", m.window.t_begin_s}, {"t_end_s", m.window.t_end_s},
        {"contact_onset_s", m.contact_onset_s}, {"contact_speed_mps", m.contact_speed_mps},
        {"colocation_mm", m.colocation_mm}, {"colocation_normal_mm", m.colocation_normal_mm},
        {"colocation_inplane_mm", m.colocation_inplane_mm}, {"peak_force_true_n", m.peak_force_true_N},
        {"peak_force_true_raw_n", m.peak_force_true_raw_N}, {"peak_force_observer_n", m.peak_force_observer_N},
        {"peak_force_static_n", m.peak_force_static_N}, {"deflection_mm", m.deflection_mm},
        {"deflection_max_mm", m.deflection_max_mm}, {"stiffness_n_per_m", m.stiffness_N_per_m},
        {"threshold_crossed_s", m.threshold_crossed_s}, {"detected_s", m.detected_s},
        {"detection_delay_ms", m.detection_delay_ms}, {"palm_to_contact_point_mm", m.palm_to_contact_point_mm},
        {"door_stiffness_n_per_m", m.door_stiffness_N_per_m}, {"door_final_deg", m.door_final_deg},
        {"door_max_deg", m.door_max_deg}, {"door_error_max_n", m.door_error_max_N}, {"door_error_pct", m.door_error_pct}};
    std::fprintf(f, "%s\n  {\"target_id\": %lld", i ? "," : "", static_cast<long long>(m.window.target_id));
    for (const auto& [name, value] : figures) std::fprintf(f, ", \"%s\": %s", name, jsonNumber(value).c_str());
    std::fprintf(f, ", \"touched\": %s, \"in_place\": %d, \"reachable\": %d, \"door_within_tolerance\": %d}",
                 m.touched ? "true" : "false", m.in_place, m.reachable, m.door_within_tolerance);
  }
  std::fprintf(f, "\n ]}\n");
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  int max_touches = kDefaultTouches;
  bool door_only = false;
  bool session_only = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--touches") == 0 && i + 1 < argc) {
      max_touches = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--trace") == 0) {
      g_trace = true;
    } else if (std::strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
      g_overrides.push_back(argv[++i]);
    } else if (std::strcmp(argv[i], "--tick-csv") == 0 && i + 1 < argc) {
      g_tick_csv = argv[++i];
    } else if (std::strcmp(argv[i], "--door-csv") == 0 && i + 1 < argc) {
      g_door_csv = argv[++i];
    } else if (std::strcmp(argv[i], "--door-trace") == 0 && i + 1 < argc) {
      g_door_trace = argv[++i];
    } else if (std::strcmp(argv[i], "--door-only") == 0) {
      door_only = true;
    } else if (std::strcmp(argv[i], "--real-only") == 0) {
      g_real_only = true;
    } else if (std::strcmp(argv[i], "--no-fifo") == 0) {
      g_fifo_priority = 0;
    } else if (std::strcmp(argv[i], "--session-only") == 0) {
      session_only = true;
    } else if (std::strcmp(argv[i], "--recording") == 0 && i + 1 < argc) {
      g_recording_dir = argv[++i];
    } else if (std::strcmp(argv[i], "--rig") == 0 && i + 1 < argc) {
      g_rig_file = argv[++i];
    } else if (std::strcmp(argv[i], "--palm") == 0 && i + 1 < argc) {
      double k = 0.0, b = 0.0;
      if (std::sscanf(argv[++i], "%lf,%lf", &k, &b) != 2 || !(k > 0.0) || !(b >= 0.0)) {
        std::fprintf(stderr, "--palm wants STIFFNESS,DAMPING (N/m, N s/m; e.g. 3000,40), got '%s'\n", argv[i]);
        return 2;
      }
      std::ostringstream palm;
      palm << "palm: {stiffness_N_per_m: " << k << ", damping_Ns_per_m: " << b << "}\n";
      g_palm_yaml = palm.str();
      std::printf("# MODIFIED hand: palm drive %g N/m, %g N s/m (scenario default 600, 40)\n", k, b);
    } else {
      std::fprintf(stderr,
                   "usage: %s [--touches N] [--trace] [--set FIELD=VALUE]... [--tick-csv FILE] [--door-csv FILE] [--door-trace FILE] [--door-only] [--rig FILE]\n"
                   "          [--session-only] [--recording DIR] [--palm STIFFNESS,DAMPING] [--real-only] [--no-fifo]\n"
                   "  --touches N: only the first N touches of the shuffled grid (default 30 on each rig; 0: all);\n"
                   "  --trace: print the controller's mode and fault changes;\n"
                   "  --real-only: the realistic rig (sim.yaml) alone, without the ideal rig's figures beside it;\n"
                   "  --set: change a ControllerConfig field (investigations only; the default is what counts);\n"
                   "  --tick-csv / --door-csv: write the update() times / the door swing's samples\n"
                   "  --door-trace FILE: every tick of the first door run (estimates, truth, the board's acceleration)\n"
                   "  --door-only: run the door alone and print its figures (no touch sessions)\n"
                   "  --session-only: run the touch session alone and print its figures (no mass error, door, replay)\n"
                   "  --recording DIR: write the first run's recording (report columns, CSV) and its figures.json\n"
                   "  --palm: the simulated hand's drive stiffness and damping (N/m, N s/m)\n"
                   "  --no-fifo: the controller's calls at SCHED_OTHER (default: SCHED_FIFO 80 when permitted, as in the node)\n"
                   "  --rig FILE: rig fields read from FILE over sim.yaml's (a variant: every changed field is printed)\n",
                   argv[0]);
      return 2;
    }
  }
  try {
    const auto bench_begin = std::chrono::steady_clock::now();
    ClosedLoopConfig config = hwall::bench::demoLoopConfig();  // the demo's rig (sim.yaml: realistic), controller (controller.yaml) and map
    if (!g_rig_file.empty()) config.rig = hwall::sim::loadRigWorldConfigFile(g_rig_file, config.rig);
    hwall::bench::matchControllerToRig(config);
    // The controller's calls as the node's control thread runs them: SCHED_FIFO when permitted.
    config.realtime_calls_priority = g_fifo_priority;
    hwall::bench::applyControllerOverrides(g_overrides, {&config.controller});
    // The ideal rig (sim_ideal.yaml) with the same controller: its figures beside the realistic ones.
    ClosedLoopConfig ideal_config = config;
    ideal_config.rig = hwall::bench::idealRigConfig();
    hwall::bench::matchControllerToRig(ideal_config);
    const bool run_ideal = !g_real_only;
    const TouchScript script;
    printLoadAverage("at start");
    printConfig(config.controller, config.rig, !g_overrides.empty());
    if (run_ideal) hwall::bench::printIdealRig("touch session and door, ideal", ideal_config.rig);
    std::printf("# figures: real_* on the realistic rig (sim.yaml); the same names without real_ on the ideal rig "
                "(sim_ideal.yaml), in this run%s\n", run_ideal ? "" : " (--real-only: NOT run)");
    const DoorSettings door;
    if (door_only) {
      const DoorResult door_run = runDoor(config, door, script);
      printDoorRun(door, door_run);
      DoorResult ideal_door;
      if (run_ideal) {
        ideal_door = runDoor(ideal_config, door, script);
        std::printf("# ideal rig:\n");
        printDoorRun(door, ideal_door);
      }
      std::printf("# --- figures (door only) ---\n");
      printTicks("door_", door_run.update_us, door_run.update_cpu_us);
      printWorstTick("door_", door_run);
      printDoorFigures("real_", door, door_run, config);
      if (run_ideal) printDoorFigures("", door, ideal_door, ideal_config);
      if (!g_recording_dir.empty())
        writeRecording(g_recording_dir, door_run.recording, door_run.session_metrics, config.controller);
      return 0;
    }

    std::vector<Touch> touches;
    int unreachable = 0;
    {
      const hwall::map::ReachabilityLookup map(hwall::map::readMapFile(config.map_path));
      touches = makeTouches(map, &unreachable);
    }
    const std::size_t grid_touches = touches.size();
    if (max_touches > 0 && static_cast<std::size_t>(max_touches) < touches.size()) touches.resize(static_cast<std::size_t>(max_touches));
    std::printf("# touches: %zu of the grid's %zu (--touches N; default %d) (grid: yaw -30..30 deg step 15, z_base "
                "0.15..0.60 m, s -0.25/0/0.25 m, d 0.72/0.82 m; %d unreachable points skipped), shuffled order\n",
                touches.size(), grid_touches, kDefaultTouches, unreachable);
    std::printf("# user: stands %.2f m in front, walk %.1f m/s, turn %.1f s, look %.1f s, reach %.1f s aimed %.0f mm behind "
                "the contact point; push along -n %.0f -> %.0f N in %.1f s, %.1f s plateau; release %.2f m in %.1f s; lower %.1f s\n",
                script.stand_off_m, script.walk_speed_mps, script.turn_s, script.look_s, script.reach_s,
                1e3 * script.reach_depth_m, script.push_start_N, script.push_peak_N, script.push_ramp_s,
                script.push_plateau_s, script.release_m, script.release_s, script.lower_s);
    std::printf("# targets: static wall at the scripted touch point (base = world - 0.84 m z), sent at 100 Hz from the "
                "start of the walk to it\n");

    const auto printSession = [](const char* label, const SessionResult& run) {
      std::printf("# session (%s rig): %.1f s sim in %.1f s wall; %d SAFE_STOPs (%d ticks, %d operator resets, %d times the "
                  "arm moved back inside its limits first), torque-clamped ticks %d, UNREACHABLE ticks %d, controller "
                  "onsets before their touch's reach %d, collision reactions %d\n",
                  label, run.sim_s, run.wall_s, run.safe_stops, run.safe_stop_ticks, run.resets, run.arm_moves,
                  run.clamped_ticks, run.unexpected_modes, run.false_onsets, run.collisions);
    };
    // 1. Touch session, realistic rig, then the same touches on the ideal rig.
    const SessionResult main_run = runTouchSession(config, touches, script);
    printSession("realistic", main_run);
    printTouchTable(touches, main_run);
    SessionResult ideal_run;
    if (run_ideal) {
      ideal_run = runTouchSession(ideal_config, touches, script);
      printSession("ideal", ideal_run);
      printTouchTable(touches, ideal_run);
    }
    if (!g_tick_csv.empty()) {
      std::FILE* f = std::fopen(g_tick_csv.c_str(), "w");
      if (f == nullptr) throw std::runtime_error("cannot write --tick-csv file '" + g_tick_csv + "'");
      std::fprintf(f, "tick,wall_us,cpu_us\n");
      for (std::size_t i = 0; i < main_run.update_us.size(); ++i)
        std::fprintf(f, "%zu,%.3f,%.3f\n", i, main_run.update_us[i], main_run.update_cpu_us[i]);
      std::fclose(f);
    }
    if (!g_recording_dir.empty()) writeRecording(g_recording_dir, main_run.recording, main_run.metrics, config.controller);
    const auto printForceRms = [&]() {
      std::printf("real_force_rms_n_observer: %.3f   (the touch session's static holds: RMS of the observer's normal force "
                  "- the true force, hwall::eval's definition, %d samples)\n",
                  main_run.metrics.force_rms_observer_N, main_run.metrics.quasi_static_samples);
      if (run_ideal)
        std::printf("ideal_force_rms_n_observer: %.3f   (the same on the ideal rig, %d samples; bench_force_estimation's "
                    "force_rms_n_observer is its own static-load test)\n",
                    ideal_run.metrics.force_rms_observer_N, ideal_run.metrics.quasi_static_samples);
    };
    // The touch session's figures on both rigs (realistic real_*, ideal unprefixed), then the
    // observer's error: the same block with or without the rest of the benchmark.
    const auto printSessionFigures = [&] {
      printTouchFigures(main_run, "real_", "", false);
      printTouchFigures(main_run, "real_", "_clean", true);
      if (run_ideal) {
        printTouchFigures(ideal_run, "", "", false);
        printTouchFigures(ideal_run, "", "_clean", true);
      }
      printForceRms();
    };
    if (session_only) {
      std::printf("# --- figures (touch session only) ---\n");
      printTicks("", main_run.update_us, main_run.update_cpu_us);
      printWorstTick("", main_run);
      printSessionFigures();
      return 0;
    }

    // 2. Mass model error: every third touch, on the realistic rig.
    std::vector<Touch> subset;
    for (std::size_t i = 0; i < touches.size(); i += 3) subset.push_back(touches[i]);
    ClosedLoopConfig mass_config = config;
    mass_config.rig.random_link_mass_error = 0.05;
    hwall::bench::printRig("mass-error session", mass_config.rig);
    const SessionResult mass_run = runTouchSession(mass_config, subset, script);
    std::printf("# mass-error session (realistic rig, random_link_mass_error 0.05, seed %llu, every third touch): %.1f s "
                "sim in %.1f s wall; %d SAFE_STOPs (%d resets, %d arm moves), onsets before reach %d\n",
                static_cast<unsigned long long>(mass_config.rig.seed), mass_run.sim_s, mass_run.wall_s,
                mass_run.safe_stops, mass_run.resets, mass_run.arm_moves, mass_run.false_onsets);
    printTouchTable(subset, mass_run);

    // 3. Door, realistic and ideal.
    const DoorResult door_run = runDoor(config, door, script);
    printDoorRun(door, door_run);
    DoorResult ideal_door;
    if (run_ideal) {
      ideal_door = runDoor(ideal_config, door, script);
      std::printf("# ideal rig:\n");
      printDoorRun(door, ideal_door);
    }

    // ---- figures ----
    std::printf("# --- figures ---\n");
    printTicks("", main_run.update_us, main_run.update_cpu_us);
    printWorstTick("", main_run);
    std::printf("tick_count: %zu   (the realistic session's ticks)\n", main_run.update_us.size());
    {
      double max_diff_Nm = 0.0;
      std::size_t allocations = 0, allocating_ticks = 0;
      const std::vector<double> replay_us =
          replayControllerInputs(config, main_run.inputs, &max_diff_Nm, &allocations, &allocating_ticks);
      std::printf("tick_replay_p50_us: %.2f\n", percentile(replay_us, 0.50));
      std::printf("tick_replay_p99_us: %.2f   (the session's first %zu controller inputs replayed back to back, no physics "
                  "in between; torques reproduced to %.1e N m)\n",
                  percentile(replay_us, 0.99), replay_us.size(), max_diff_Nm);
      std::printf("tick_replay_max_us: %.2f\n", maxOf(replay_us));
      std::printf("update_heap_allocations: %zu in %zu of %zu calls\n", allocations, allocating_ticks, replay_us.size());
      // The work per tick without the machine's interference: each input's fastest of
      // kReplayRepeats replays (a shared VM's other tenants and interrupts only ever add
      // time; the work itself is the same every repeat, the torques identical).
      std::vector<double> fastest_us = replay_us;
      for (int repeat = 1; repeat < kReplayRepeats; ++repeat) {
        double diff_Nm = 0.0;
        std::size_t repeat_allocations = 0, repeat_allocating = 0;
        const std::vector<double> again_us =
            replayControllerInputs(config, main_run.inputs, &diff_Nm, &repeat_allocations, &repeat_allocating);
        for (std::size_t k = 0; k < fastest_us.size(); ++k) fastest_us[k] = std::min(fastest_us[k], again_us[k]);
      }
      std::printf("tick_work_p50_us: %.2f\n", percentile(fastest_us, 0.50));
      std::printf("tick_work_p99_us: %.2f   (per input the fastest of %d back-to-back replays: update()'s work without "
                  "the machine's interference)\n",
                  percentile(fastest_us, 0.99), kReplayRepeats);
      std::printf("tick_work_max_us: %.2f\n", maxOf(fastest_us));
      const std::vector<double> cold_us = coldCacheReplay_cpu_us(config, main_run.inputs, 20);
      std::printf("tick_cold_cache_p50_us: %.2f\n", percentile(cold_us, 0.50));
      std::printf("tick_cold_cache_max_us: %.2f   (thread CPU time of %zu updates of the replay, each after the caches "
                  "were emptied (64 MB written): a tick's work when another process has taken every cache)\n",
                  maxOf(cold_us), cold_us.size());
    }
    printTicks("door_", door_run.update_us, door_run.update_cpu_us);
    printWorstTick("door_", door_run);

    printSessionFigures();
    printTouchFigures(mass_run, "real_", "_mass_error", false);
    printTouchFigures(mass_run, "real_", "_mass_error_clean", true);

    printDoorFigures("real_", door, door_run, config);
    if (run_ideal) printDoorFigures("", door, ideal_door, ideal_config);
    printLoadAverage("at end");
    std::printf("bench_wall_s: %.1f\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_begin).count());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_haptic_controller: %s\n", e.what());
    return 1;
  }
  return 0;
}
