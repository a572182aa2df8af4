// The haptic controller on the simulated rig, in one process (controller_rig.hpp's loop: DART
// rig of bench_rig.hpp with friction and torque-sensor noise, simulated user, HapticController
// with its shipped default ControllerConfig, targets at 100 Hz, one tick of command delay).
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
//                                         [--palm STIFFNESS,DAMPING]
// --set changes a ControllerConfig field for an investigation and says so in the output; the
// figures that count are those of the shipped default (no --set).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>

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

#include "controller_rig.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/scenario.hpp"

// Heap allocations inside HapticController::update() (the project's rule: none per tick) are
// counted in the replay by interposing malloc and friends (glibc's own entry points do the
// work); counting is on only around the replayed update() calls.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::bench::ControllerRig;
using hwall::bench::ControllerRigConfig;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::TargetKind;

constexpr double kDeg = M_PI / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// iiwa_link_0 stands on the 0.84 m cart (docs/architecture.md); checked against the rig.
constexpr double kBaseHeight_m = 0.84;

// ---- statistics -------------------------------------------------------------------------

// Nearest-rank percentile (p in [0, 1]) of the finite values; NaN if there are none.
double percentile(std::vector<double> values, double p) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
               values.end());
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const std::size_t rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(values.size())));
  return values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
}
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
  double first_touch_s = kNaN;        // the palm first touches the board (any force)
  double first_touch_col_mm = kNaN;   // |panel origin - contact point| then
  double first_touch_tilt_deg = kNaN; // angle between the true board normal and the wall's then
  double onset_s = kNaN;              // TRUE force first above the controller's threshold
  double detect_s = kNaN;             // the controller's first onset after the reach started
  int controller_onsets = 0;          // onsets the controller reported in this touch's window
  Mode mode_at_onset = Mode::kIdle;   // the controller's mode at the true onset
  double lead_s = kNaN;               // status().board_arrived held this long before the palm's first touch
  double ref_lead_s = kNaN;           // the reference stood at the contact point this long before it (path vs. convergence)
  double speed_before_mps = kNaN;     // DART panel frame speed the tick before the palm's first touch
  double speed_true_mps = kNaN;       // DART panel frame speed at the true onset
  double speed_ctrl_mps = kNaN;       // status().V_BasePanel linear norm at the true onset
  double col_normal_mm = kNaN;        // n . (p_panel - p_contact): > 0 in front of the wall
  double col_plane_mm = kNaN;         // in-plane distance
  double col_mm = kNaN;               // 3-D distance
  bool safe_stop = false;             // SAFE_STOP at some tick of this touch's window
  double peak_f_N = 0.0;
  double stiffness_N_per_m = kNaN;
  double defl30_mm = kNaN;            // mean deflection within 1 N of 30 N
  Eigen::Vector3d p_onset = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_onset = Eigen::Vector3d::UnitX();
  std::vector<Eigen::Vector2d> hold;  // (deflection m along -n, true force N)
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
  std::vector<TouchResult> touches;
  std::vector<double> update_us;
  std::vector<double> update_cpu_us;
  int safe_stop_ticks = 0;
  int safe_stops = 0;         // entries into SAFE_STOP
  int resets = 0;             // operator resets
  int arm_moves = 0;          // the operator moved the arm back inside its limits
  int clamped_ticks = 0;
  int unexpected_modes = 0;   // ticks in UNREACHABLE (all targets are reachable)
  double board_speed_max_mps = 0.0;  // true board (panel origin) speed, whole session
  int false_onsets = 0;       // controller onsets before the reach of their touch started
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

void checkBaseHeight(const ControllerRig& loop) {
  const Eigen::Vector3d p = loop.worldFromBase(Eigen::Vector3d::Zero());
  if ((p - Eigen::Vector3d(0.0, 0.0, kBaseHeight_m)).norm() > 1e-9) {
    throw std::runtime_error("bench_haptic_controller: iiwa_link_0 is not at (0, 0, 0.84) in the world; update kBaseHeight_m");
  }
}

// Stiffness fit (least squares f = a + k dx over HOLD samples with f >= 5 N) and deflections.
void fitHold(TouchResult& r, double peak_N) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0, d30 = 0, n30 = 0;
  for (const Eigen::Vector2d& s : r.hold) {
    if (s.y() >= peak_N - 1.0 && s.y() <= peak_N + 1.0) {
      d30 += s.x();
      n30 += 1;
    }
    if (s.y() < 5.0) continue;
    sx += s.x(); sy += s.y(); sxx += s.x() * s.x(); sxy += s.x() * s.y(); n += 1;
  }
  if (n30 > 0) r.defl30_mm = 1e3 * d30 / n30;
  const double den = n * sxx - sx * sx;
  if (n >= 20 && den > 0.0) r.stiffness_N_per_m = (n * sxy - sx * sy) / den;
}

// --trace: print every change of the controller's mode or fault (for investigations).
bool g_trace = false;
std::string g_door_csv;  // --door-csv FILE: the door swing's samples
std::string g_tick_csv;  // --tick-csv FILE: the touch session's update() times

// --set NAME=VALUE: a ControllerConfig field changed for an investigation (printed; the
// shipped default is what the figures are about).
double* configField(hwall::control::ControllerConfig& c, const std::string& name) {
  return hwall::control::controllerConfigNumber(c, name);  // every double field, by visitFields' name
}
std::vector<std::string> g_overrides;  // "name=value" as given

void traceStatus(const char* run, const ControllerRig& loop, Mode last_mode, hwall::control::Fault& last_fault) {
  const hwall::control::ControllerStatus& st = loop.status();
  if (!g_trace || (st.mode == last_mode && st.fault == last_fault)) return;
  const hwall::bench::LoopTruth& truth = loop.truth();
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
void operatorReset(ControllerRig& loop, double& still_since_s, int& resets, int& arm_moves) {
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

// DART's contact between the flat palm and the board flickers now and then: for one step a
// contact point drops out (the force reads 0 or half) and the next step makes up for it (twice
// the force), the same impulse over two steps. The true force is therefore judged as the
// centred median over kSmoothTicks steps (5 ms): it removes such one- and two-step outliers
// and passes a monotone signal (a push's ramp, its threshold crossing) unchanged.
constexpr int kSmoothTicks = 5;

double median(double* values, int count) {
  std::nth_element(values, values + count / 2, values + count);
  return values[count / 2];
}

// What one tick showed, kept until the smoothing window around it is complete.
struct TickSnapshot {
  hwall::bench::LoopTruth truth;
  Mode mode = Mode::kIdle;
  double arrived_since_s = kNaN;  // status().board_arrived continuously since then
  double ref_since_prev_s = kNaN;  // the reference within 0.5 mm of the touch's contact point since then, the tick before
  double speed_ctrl_mps = 0.0;
  double speed_prev_mps = 0.0;    // true board speed the tick before
  double arrived_since_prev_s = kNaN;  // arrived_since_s the tick before
  std::int32_t sample_index = -1;
  std::size_t touch = 0;
  bool sent = false;
};

SessionResult runTouchSession(const ControllerRigConfig& config, std::vector<Touch> touches, const TouchScript& script) {
  SessionResult out;
  out.touches.resize(touches.size());
  hwall::sim::Scenario scenario = touchScenario(touches, script);
  ControllerRigConfig cfg = config;
  cfg.expected_ticks = static_cast<std::size_t>(scenario.duration_s() / cfg.rig.time_step_s) + 16;
  const auto wall_begin = std::chrono::steady_clock::now();
  ControllerRig loop(cfg, std::move(scenario));
  checkBaseHeight(loop);
  const double threshold_N = loop.controller().config().contact_threshold_N;
  const std::vector<double>& samples_rad = loop.map().map().yaw_samples_rad;

  // Judges the snapshot at the centre of the window with the window's mean true force.
  const auto evaluate = [&](const TickSnapshot& snap, double f_N) {
    if (!snap.sent) return;
    const Touch& touch = touches[snap.touch];
    TouchResult& r = out.touches[snap.touch];
    const double t = snap.truth.t_s;
    if (t < touch.reach_s || t > touch.end_s) return;
    const Eigen::Vector3d n_target =
        normalOf(snap.sample_index >= 0 ? samples_rad[static_cast<std::size_t>(snap.sample_index)] : touch.yaw_rad);
    const Eigen::Vector3d p = snap.truth.X_BasePanel.translation();
    if (!std::isfinite(r.first_touch_s) && snap.truth.palm_on_board) {
      r.first_touch_s = t;
      r.first_touch_col_mm = 1e3 * (p - touch.p_BaseContact_m).norm();
      r.first_touch_tilt_deg =
          std::acos(std::clamp(snap.truth.X_BasePanel.linear().col(2).dot(n_target), -1.0, 1.0)) / kDeg;
      // The touch itself moves the board: judge the board as it was the tick before.
      r.lead_s = std::isfinite(snap.arrived_since_prev_s) ? t - snap.arrived_since_prev_s : kNaN;
      r.ref_lead_s = std::isfinite(snap.ref_since_prev_s) ? t - snap.ref_since_prev_s : kNaN;
      r.speed_before_mps = snap.speed_prev_mps;
    }
    if (t <= touch.release_s) r.peak_f_N = std::max(r.peak_f_N, f_N);
    if (!std::isfinite(r.onset_s) && f_N > threshold_N && t <= touch.release_s) {
      r.onset_s = t;
      r.mode_at_onset = snap.mode;
      r.speed_true_mps = snap.truth.v_BasePanel_mps.norm();
      r.speed_ctrl_mps = snap.speed_ctrl_mps;
      const Eigen::Vector3d e = p - touch.p_BaseContact_m;
      r.col_normal_mm = 1e3 * n_target.dot(e);
      r.col_plane_mm = 1e3 * (e - n_target * n_target.dot(e)).norm();
      r.col_mm = 1e3 * e.norm();
      r.p_onset = p;
      r.n_onset = snap.truth.X_BasePanel.linear().col(2);
    }
    if (std::isfinite(r.onset_s) && t <= touch.release_s && snap.mode == Mode::kHold) {
      r.hold.emplace_back(-r.n_onset.dot(p - r.p_onset), f_N);
    }
  };

  out.inputs.initial = loop.state();
  bool replay_open = true;
  out.inputs.states.reserve(kReplayTicks);
  out.inputs.tau_Nm.reserve(kReplayTicks);
  std::vector<TickSnapshot> ring(kSmoothTicks);
  std::size_t ticks = 0;
  std::size_t current = 0;
  bool sent = false;
  double last_onset_s = loop.status().contact_time_s;
  double arrived_since_s = kNaN;
  double ref_since_s = kNaN;
  double speed_prev_mps = 0.0;
  Mode last_mode = loop.status().mode;
  hwall::control::Fault last_fault = loop.status().fault;
  double still_since_s = kNaN;
  while (!loop.finished()) {
    // The VR side: the current touch's target from its walk on.
    while (current + 1 < touches.size() && loop.time_s() >= touches[current + 1].target_s - 1e-9) {
      ++current;
      sent = false;
    }
    if (!sent && loop.time_s() >= touches[current].target_s - 1e-9) {
      loop.setTarget(wallTarget(touches[current]));
      sent = true;
    }
    loop.tick();
    if (replay_open && out.inputs.states.size() < kReplayTicks) {
      if (loop.targetSent()) out.inputs.targets.emplace_back(out.inputs.states.size(), loop.target());
      out.inputs.states.push_back(loop.state());
      out.inputs.tau_Nm.push_back(loop.torqueCommand_Nm());
    }
    const hwall::control::ControllerStatus& st = loop.status();
    const hwall::bench::LoopTruth& truth = loop.truth();
    if (st.mode == Mode::kSafeStop && last_mode != Mode::kSafeStop) ++out.safe_stops;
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
        else if (!std::isfinite(r.detect_s)) r.detect_s = st.contact_time_s;
      }
    }
    TickSnapshot& snap = ring[ticks % kSmoothTicks];
    snap.truth = truth;
    snap.mode = st.mode;
    snap.arrived_since_s = arrived_since_s;
    snap.arrived_since_prev_s = arrived_since_prev_s;
    snap.ref_since_prev_s = ref_since_prev_s;
    snap.speed_prev_mps = speed_prev_mps;
    speed_prev_mps = truth.v_BasePanel_mps.norm();
    snap.speed_ctrl_mps = st.V_BasePanel.head<3>().norm();
    snap.sample_index = st.sample_index;
    snap.touch = current;
    snap.sent = sent;
    ++ticks;
    if (ticks >= static_cast<std::size_t>(kSmoothTicks)) {
      double f_N[kSmoothTicks];
      for (int i = 0; i < kSmoothTicks; ++i) f_N[i] = ring[static_cast<std::size_t>(i)].truth.f_perp_N;
      evaluate(ring[(ticks - 1 - kSmoothTicks / 2) % kSmoothTicks], median(f_N, kSmoothTicks));
    }
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  out.sim_s = loop.time_s();
  out.update_us = loop.updateDurations_us();
  out.update_cpu_us = loop.updateCpuTimes_us();
  for (TouchResult& r : out.touches) fitHold(r, script.push_peak_N);
  return out;
}

constexpr int kReplayRepeats = 5;

// The recorded inputs fed to a fresh controller back to back (no physics, no simulated user
// between the calls): update()'s own cost without the cache and branch-predictor state that
// DART's step leaves behind. Returns the wall times; *max_diff_Nm is the largest difference
// from the session's torques (0: the replay did exactly the session's work); *allocations the
// heap allocations inside the update() calls, *allocating_ticks in how many calls.
std::vector<double> replayControllerInputs(const ControllerRigConfig& config, const RecordedInputs& in,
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
  std::vector<DoorSample> samples;   // the swing: push_door action, door engaged and in contact
  double max_angle_rad = 0.0;        // of the true board about the hinge
  double model_max_angle_rad = 0.0;  // of the controller's door state
  std::vector<double> update_us;
  std::vector<double> update_cpu_us;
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

DoorResult runDoor(const ControllerRigConfig& config, const DoorSettings& door, const TouchScript& s) {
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
  ControllerRigConfig cfg = config;
  cfg.expected_ticks = static_cast<std::size_t>(scenario.duration_s() / cfg.rig.time_step_s) + 16;
  const auto wall_begin = std::chrono::steady_clock::now();
  ControllerRig loop(cfg, std::move(scenario));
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
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= target_s - 1e-9) {
      loop.setTarget(target);
      sent = true;
    }
    loop.tick();
    const hwall::control::ControllerStatus& st = loop.status();
    const hwall::bench::LoopTruth& truth = loop.truth();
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
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  out.sim_s = loop.time_s();
  out.update_us = loop.updateDurations_us();
  out.update_cpu_us = loop.updateCpuTimes_us();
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
              modified ? "MODIFIED ControllerConfig (see above; NOT the shipped default)"
                       : "shipped default ControllerConfig (unchanged)",
              c.contact_threshold_N, c.release_threshold_N, c.release_time_s, c.velocity_limit_fraction);
  std::printf("#   approach K %.0f N/m, %.0f N m/rad; hold K %.0f N/m, %.0f N m/rad; damping ratio %.2f on %.1f kg / "
              "%.2f kg m^2; integral %.1f /s (limit %.0f N)\n",
              c.approach_stiffness_N_per_m, c.approach_rot_stiffness_Nm_per_rad, c.hold_stiffness_N_per_m,
              c.hold_rot_stiffness_Nm_per_rad, c.damping_ratio, c.effective_mass_kg, c.effective_inertia_kg_m2,
              c.integral_gain_per_s, c.integral_limit_N);
  std::printf("#   observer gain %.0f /s, filter %.2f; motion limits %.2f m/s, %.1f m/s^2, %.0f m/s^3, %.2f rad/s\n",
              c.observer.gain_per_s, c.observer.filter_constant, c.motion.speed_mps, c.motion.accel_mps2,
              c.motion.jerk_mps3, c.motion.yaw_rate_rad_s);
  std::printf("# rig: bench_rig.hpp: dt %.4f s, joint damping %.2f N m s/rad, Coulomb friction %.2f N m, "
              "torque sensor noise %.3f N m\n",
              rig.time_step_s, rig.joint_damping_Nm_s_rad.size() ? rig.joint_damping_Nm_s_rad[0] : 0.0,
              rig.joint_coulomb_friction_Nm.size() ? rig.joint_coulomb_friction_Nm[0] : 0.0,
              rig.torque_sensor.noise_sigma_Nm);
}

void printTouchTable(const std::vector<Touch>& touches, const SessionResult& res) {
  std::printf("# per touch: lead_s = board_arrived before the palm's first touch (ref_s: the reference at the contact point before it); v0 = true board speed the tick "
              "before it; at the true onset (force > threshold): mode, detect (controller onset - true onset), v (true), "
              "vctl (status), col_n / col_t / col (panel origin - contact point: along n, in-plane, 3-D), col1st (3-D at "
              "the first touch), tilt1st (board normal vs. the wall's at the first touch); k, d30 (hold fit and deflection at 30 N); onsets (controller's, this touch)\n");
  std::printf("#  id yaw_deg  x_m    y_m    z_m   lead_s  ref_s v0_mm_s mode_at_onset detect_ms v_mm_s vctl_mm_s col_n_mm col_t_mm "
              "col_mm col1st_mm tilt1st_deg k_N_per_m d30_mm f_peak_N onsets safe_stop\n");
  for (std::size_t i = 0; i < touches.size(); ++i) {
    const Touch& t = touches[i];
    const TouchResult& r = res.touches[i];
    std::printf("# %3d %6.1f %6.3f %6.3f %6.3f %7.3f %6.3f %7.2f %-11s %8.2f %7.2f %8.2f %8.3f %8.3f %6.3f %8.3f %11.2f %9.0f %6.3f %7.1f %3d %s\n",
                t.id, t.yaw_rad / kDeg, t.p_BaseContact_m.x(), t.p_BaseContact_m.y(), t.p_BaseContact_m.z(), r.lead_s, r.ref_lead_s,
                1e3 * r.speed_before_mps, hwall::control::toString(r.mode_at_onset), 1e3 * (r.detect_s - r.onset_s), 1e3 * r.speed_true_mps,
                1e3 * r.speed_ctrl_mps, r.col_normal_mm, r.col_plane_mm, r.col_mm, r.first_touch_col_mm,
                r.first_touch_tilt_deg, r.stiffness_N_per_m, r.defl30_mm, r.peak_f_N, r.controller_onsets, r.safe_stop ? "yes" : "no");
  }
}

template <typename F>
std::vector<double> collect(const SessionResult& res, F f) {
  std::vector<double> v;
  for (const TouchResult& r : res.touches) v.push_back(f(r));
  return v;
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
// the touch's window); `suffix` goes on every name.
void printTouchFigures(const SessionResult& run, const char* suffix, bool clean_only) {
  SessionResult sel;
  for (const TouchResult& r : run.touches) {
    if (!clean_only || !r.safe_stop) sel.touches.push_back(r);
  }
  const char* x = suffix;
  const std::vector<double> onset = collect(sel, [](const TouchResult& r) { return r.onset_s; });
  const std::vector<double> first = collect(sel, [](const TouchResult& r) { return r.first_touch_s; });
  std::printf("touches%s: %zu; palm touched the board in %zu, true force passed the threshold in %zu\n", x,
              sel.touches.size(), countFinite(first), countFinite(onset));
  if (!clean_only) std::printf("board_speed_max_mps%s: %.3f   (true board, whole session)\n", x, run.board_speed_max_mps);
  const std::vector<double> lead = collect(sel, [](const TouchResult& r) { return r.lead_s; });
  std::printf("board_arrived_before_hand%s: %zu of %zu   (status().board_arrived before the palm's first touch; min lead "
              "%.3f s, p50 %.3f s)\n",
              x, countFinite(lead), countFinite(first), minOf(lead), percentile(lead, 0.5));

  const std::vector<double> detect = collect(sel, [](const TouchResult& r) { return 1e3 * (r.detect_s - r.onset_s); });
  const std::size_t early = static_cast<std::size_t>(std::count_if(detect.begin(), detect.end(), [](double d) { return d < 0.0; }));
  std::printf("contact_detect_p50_ms%s: %.2f   (%zu touches detected; %zu of them before the true onset: a false "
              "contact, the estimate passed the threshold without the hand)\n",
              x, percentile(detect, 0.50), countFinite(detect), early);
  std::printf("contact_detect_p99_ms%s: %.2f\n", x, percentile(detect, 0.99));
  std::printf("contact_detect_ms%s: %.2f   (max over touches)\n", x, maxOf(detect));

  const std::vector<double> speed = collect(sel, [](const TouchResult& r) { return r.speed_true_mps; });
  const std::vector<double> speed_ctl = collect(sel, [](const TouchResult& r) { return r.speed_ctrl_mps; });
  const std::vector<double> speed0 = collect(sel, [](const TouchResult& r) { return r.speed_before_mps; });
  std::printf("contact_speed_p50_mps%s: %.4f\n", x, percentile(speed, 0.50));
  std::printf("contact_speed_max_mps%s: %.4f\n", x, maxOf(speed));
  std::printf("contact_speed_ctrl_p99_mps%s: %.4f   (status().V_BasePanel at the true onset)\n", x, percentile(speed_ctl, 0.99));
  std::printf("board_speed_before_touch_p99_mps%s: %.4f   (true, the tick before the palm's first touch: the board's own "
              "motion, not the push of the hand's impact)\n",
              x, percentile(speed0, 0.99));
  std::printf("contact_speed_p99_mps%s: %.4f   (true board speed at the true onset, p99 over touches)\n", x,
              percentile(speed, 0.99));

  const std::vector<double> k = collect(sel, [](const TouchResult& r) { return r.stiffness_N_per_m; });
  const std::vector<double> d30 = collect(sel, [](const TouchResult& r) { return r.defl30_mm; });
  std::printf("hold_stiffness_p50_n_per_m%s: %.0f\n", x, percentile(k, 0.5));
  std::printf("hold_stiffness_n_per_m%s: %.0f   (min over %zu touches' fits)\n", x, minOf(k), countFinite(k));
  std::printf("deflection_mm_at_30n_p50%s: %.3f\n", x, percentile(d30, 0.5));
  std::printf("deflection_mm_at_30n%s: %.3f   (max over touches, from the true-onset pose)\n", x, maxOf(d30));

  const std::vector<double> col_n = collect(sel, [](const TouchResult& r) { return std::abs(r.col_normal_mm); });
  const std::vector<double> col_t = collect(sel, [](const TouchResult& r) { return r.col_plane_mm; });
  const std::vector<double> col = collect(sel, [](const TouchResult& r) { return r.col_mm; });
  const std::vector<double> col1 = collect(sel, [](const TouchResult& r) { return r.first_touch_col_mm; });
  std::printf("colocation_normal_max_mm%s: %.3f   (|n . (p_panel - p_contact)| at the true onset)\n", x, maxOf(col_n));
  std::printf("colocation_inplane_max_mm%s: %.3f\n", x, maxOf(col_t));
  std::printf("colocation_p50_mm%s: %.3f\n", x, percentile(col, 0.50));
  std::printf("colocation_p99_mm%s: %.3f\n", x, percentile(col, 0.99));
  std::printf("colocation_first_touch_max_mm%s: %.3f   (3-D, when the palm first touches)\n", x, maxOf(col1));
  const std::vector<double> tilt1 = collect(sel, [](const TouchResult& r) { return r.first_touch_tilt_deg; });
  std::printf("tilt_first_touch_deg%s: p50 %.2f, max %.2f   (the board normal against the wall's, when the palm first touches)\n", x,
              percentile(tilt1, 0.5), maxOf(tilt1));
  std::printf("colocation_mm%s: %.3f   (max over touches, 3-D, at the true onset)\n", x, maxOf(col));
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

// Door: error of the true force against the door law on the true board motion. The law is
// the one the target gives, k dx + b dx'; the door also has the controller's virtual mass m
// (door_virtual_mass_kg), so the error is printed against m ddx + b dx' + k dx too: the two
// differ where the door accelerates (a tap, the door swinging back into the hand).
void printDoorFigures(const DoorSettings& door, const DoorResult& door_run, const ControllerRigConfig& config) {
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
  std::printf("door_swing_samples: %zu (k*dx >= 10 N: %zu)\n", door_run.samples.size(), rel_kb.size());
  std::printf("door_max_angle_deg: %.1f   (true board; controller's door state %.1f)\n", door_run.max_angle_rad / kDeg,
              door_run.model_max_angle_rad / kDeg);
  std::printf("door_peak_force_n: %.2f\n", f_max);
  std::printf("door_force_error_p95_pct: %.2f   (|f_true - (k dx + b dx')| / (k dx), k dx >= 10 N)\n", percentile(rel_kb, 0.95));
  std::printf("door_force_error_k_only_max_pct: %.2f   (against k dx alone)\n", maxOf(rel_k));
  std::printf("door_force_error_raw_max_pct: %.2f   (per-tick true force, contact flicker included)\n", maxOf(rel_raw));
  std::printf("door_force_error_model_state_max_pct: %.2f   (dx from the controller's door state, not the true board)\n",
              maxOf(rel_model));
  std::printf("door_force_error_low_p95_n: %.3f   (absolute, k dx < 10 N)\n", percentile(abs_kb_low, 0.95));
  std::printf("door_force_error_low_max_n: %.3f\n", maxOf(abs_kb_low));
  std::printf("door_force_error_with_mass_max_pct: %.2f   (against m ddx + b dx' + k dx, m = %.2f kg, k dx >= 10 N)\n",
              maxOf(rel_mass), m);
  std::printf("door_force_error_with_mass_low_p95_n: %.3f   (k dx < 10 N)\n", percentile(abs_mass_low, 0.95));
  std::printf("door_force_error_with_mass_low_max_n: %.3f\n", maxOf(abs_mass_low));
  std::printf("door_force_error_pct: %.2f   (max over the swing, k dx >= 10 N, against k dx + b dx' on the true board)\n",
              maxOf(rel_kb));
  std::printf("door_force_error_of_tolerance: %.2f   (max over the swing of |f_true - (k dx + b dx')| / max(5 %% of k dx, "
              "0.5 N): <= 1 is within the target)\n",
              maxOf(of_tolerance));
}

}  // namespace

int main(int argc, char** argv) {
  int max_touches = -1;
  bool door_only = false;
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
    } else if (std::strcmp(argv[i], "--door-only") == 0) {
      door_only = true;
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
                   "usage: %s [--touches N] [--trace] [--set FIELD=VALUE]... [--tick-csv FILE] [--door-csv FILE] [--door-only]\n"
                   "          [--palm STIFFNESS,DAMPING]\n"
                   "  --touches N: only the first N touches; --trace: print the controller's mode and fault changes;\n"
                   "  --set: change a ControllerConfig field (investigations only; the default is what counts);\n"
                   "  --tick-csv / --door-csv: write the update() times / the door swing's samples\n"
                   "  --door-only: run the door alone and print its figures (no touch sessions)\n"
                   "  --palm: the simulated hand's drive stiffness and damping (N/m, N s/m)\n",
                   argv[0]);
      return 2;
    }
  }
  try {
    const auto bench_begin = std::chrono::steady_clock::now();
    ControllerRigConfig config;  // bench_rig.hpp's rig, default ControllerConfig, shipped map
    for (const std::string& o : g_overrides) {
      const std::size_t eq = o.find('=');
      if (eq == std::string::npos) throw std::invalid_argument("--set wants FIELD=VALUE, got '" + o + "'");
      double* field = configField(config.controller, o.substr(0, eq));
      const double before = *field;
      *field = std::stod(o.substr(eq + 1));
      std::printf("# MODIFIED ControllerConfig: %s = %g (shipped default %g)\n", o.substr(0, eq).c_str(), *field, before);
    }
    const TouchScript script;
    printLoadAverage("at start");
    printConfig(config.controller, config.rig, !g_overrides.empty());
    const DoorSettings door;
    if (door_only) {
      const DoorResult door_run = runDoor(config, door, script);
      printDoorRun(door, door_run);
      std::printf("# --- figures (door only) ---\n");
      printTicks("door_", door_run.update_us, door_run.update_cpu_us);
      printDoorFigures(door, door_run, config);
      return 0;
    }

    std::vector<Touch> touches;
    int unreachable = 0;
    {
      const hwall::map::ReachabilityLookup map(hwall::map::readMapFile(config.map_path));
      touches = makeTouches(map, &unreachable);
    }
    if (max_touches > 0 && static_cast<std::size_t>(max_touches) < touches.size()) touches.resize(static_cast<std::size_t>(max_touches));
    std::printf("# touches: %zu (grid: yaw -30..30 deg step 15, z_base 0.15..0.60 m, s -0.25/0/0.25 m, d 0.72/0.82 m; "
                "%d unreachable points skipped), shuffled order\n",
                touches.size(), unreachable);
    std::printf("# user: stands %.2f m in front, walk %.1f m/s, turn %.1f s, look %.1f s, reach %.1f s aimed %.0f mm behind "
                "the contact point; push along -n %.0f -> %.0f N in %.1f s, %.1f s plateau; release %.2f m in %.1f s; lower %.1f s\n",
                script.stand_off_m, script.walk_speed_mps, script.turn_s, script.look_s, script.reach_s,
                1e3 * script.reach_depth_m, script.push_start_N, script.push_peak_N, script.push_ramp_s,
                script.push_plateau_s, script.release_m, script.release_s, script.lower_s);
    std::printf("# targets: static wall at the scripted touch point (base = world - 0.84 m z), sent at 100 Hz from the "
                "start of the walk to it\n");

    // 1. Touch session.
    const SessionResult main_run = runTouchSession(config, touches, script);
    std::printf("# session: %.1f s sim in %.1f s wall; %d SAFE_STOPs (%d ticks, %d operator resets, %d times the arm "
                "moved back inside its limits first), torque-clamped ticks %d, UNREACHABLE ticks %d, controller onsets "
                "before their touch's reach %d\n",
                main_run.sim_s, main_run.wall_s, main_run.safe_stops, main_run.safe_stop_ticks, main_run.resets,
                main_run.arm_moves, main_run.clamped_ticks, main_run.unexpected_modes, main_run.false_onsets);
    printTouchTable(touches, main_run);
    if (!g_tick_csv.empty()) {
      std::FILE* f = std::fopen(g_tick_csv.c_str(), "w");
      if (f == nullptr) throw std::runtime_error("cannot write --tick-csv file '" + g_tick_csv + "'");
      std::fprintf(f, "tick,wall_us,cpu_us\n");
      for (std::size_t i = 0; i < main_run.update_us.size(); ++i)
        std::fprintf(f, "%zu,%.3f,%.3f\n", i, main_run.update_us[i], main_run.update_cpu_us[i]);
      std::fclose(f);
    }

    // 2. Mass model error: every third touch.
    std::vector<Touch> subset;
    for (std::size_t i = 0; i < touches.size(); i += 3) subset.push_back(touches[i]);
    ControllerRigConfig mass_config = config;
    mass_config.rig.random_link_mass_error = 0.05;
    const SessionResult mass_run = runTouchSession(mass_config, subset, script);
    std::printf("# mass-error session (random_link_mass_error 0.05, seed %llu, every third touch): %.1f s sim in %.1f s "
                "wall; %d SAFE_STOPs (%d resets, %d arm moves), onsets before reach %d\n",
                static_cast<unsigned long long>(mass_config.rig.seed), mass_run.sim_s, mass_run.wall_s,
                mass_run.safe_stops, mass_run.resets, mass_run.arm_moves, mass_run.false_onsets);
    printTouchTable(subset, mass_run);

    // 3. Door.
    const DoorResult door_run = runDoor(config, door, script);
    printDoorRun(door, door_run);

    // ---- figures ----
    std::printf("# --- figures ---\n");
    printTicks("", main_run.update_us, main_run.update_cpu_us);
    std::printf("tick_count: %zu\n", main_run.update_us.size());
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
    }
    printTicks("door_", door_run.update_us, door_run.update_cpu_us);

    printTouchFigures(main_run, "", false);
    printTouchFigures(main_run, "_clean", true);
    printTouchFigures(mass_run, "_mass_error", false);
    printTouchFigures(mass_run, "_mass_error_clean", true);

    printDoorFigures(door, door_run, config);
    printLoadAverage("at end");
    std::printf("bench_wall_s: %.1f\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_begin).count());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_haptic_controller: %s\n", e.what());
    return 1;
  }
  return 0;
}
