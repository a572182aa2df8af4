#include "hwall/sim/fault_cases.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <utility>

#include "hwall/sim/scenario.hpp"

namespace hwall::sim {
namespace {

using hwall::control::Fault;
using hwall::control::HapticTarget;
using hwall::control::Mode;

// The touched wall (base frame) and where the user stands (world = base + 0.84 m z: the cart).
const Eigen::Vector3d kContact_Base_m(0.80, 0.0, 0.40);
constexpr double kBaseHeight_m = 0.84;
constexpr double kStandOff_m = 0.45;
// The run's timeline (s): the board travels from the home pose during the first stand.
constexpr double kFirstStand_s = 2.0;
constexpr double kLook_s = 0.3;
constexpr double kReach_s = 0.7;
constexpr double kPushRamp_s = 0.8;
constexpr double kPushPlateau_s = 1.5;
constexpr double kLastStand_s = 1.5;
// The fault's window for the peak figures runs on this long after its end.
constexpr double kAfter_s = 1.0;

std::string v3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

Scenario touchScenario(double push_peak_N) {
  const Eigen::Vector3d n(1.0, 0.0, 0.0);
  const Eigen::Vector3d p_World = kContact_Base_m + Eigen::Vector3d(0.0, 0.0, kBaseHeight_m);
  const Eigen::Vector3d spot = p_World + kStandOff_m * n;
  std::ostringstream y;
  y << "name: fault_case_touch\n";
  y << "start: {x_m: " << spot.x() << ", y_m: " << spot.y() << ", yaw_deg: 180}\n";
  y << "actions:\n";
  y << "  - stand: {duration_s: " << kFirstStand_s << "}\n";
  y << "  - look: {at: " << v3(p_World) << ", duration_s: " << kLook_s << "}\n";
  y << "  - reach: {to: " << v3(p_World) << ", palm_normal: " << v3(-n) << ", duration_s: " << kReach_s << "}\n";
  y << "  - push: {force_N: [[0.0, 0.0], [" << kPushRamp_s << ", " << push_peak_N << "], ["
    << kPushRamp_s + kPushPlateau_s << ", " << push_peak_N << "]], direction: " << v3(-n) << ", max_travel_m: 0.08}\n";
  y << "  - release: {distance_m: 0.12, duration_s: 0.4}\n";
  y << "  - lower: {duration_s: 0.6}\n";
  y << "  - stand: {duration_s: " << kLastStand_s << "}\n";
  return parseScenarioString(y.str(), "fault case touch");
}

double phaseStart_s(const Scenario& s, FaultPhase phase) {
  switch (phase) {
    case FaultPhase::kBeforeReach: return s.actions[0].start_s;
    case FaultPhase::kMidReach: return s.actions[2].start_s + 0.5 * s.actions[2].duration_s;
    case FaultPhase::kHold: return s.actions[3].start_s + kPushRamp_s;  // the plateau's start
  }
  return 0.0;
}

FaultCase make(std::string name, FaultKind kind, FaultPhase phase, double start_s, double duration_s,
               double magnitude, std::string documented) {
  FaultCase c;
  c.name = std::move(name);
  c.fault.kind = kind;
  c.fault.start_s = start_s;
  c.fault.duration_s = duration_s;
  c.fault.magnitude = magnitude;
  c.phase = phase;
  c.documented = std::move(documented);
  return c;
}

// A 5-sample centred median of the palm's true force (DART's contact flickers for a step or
// two: the benchmark's kSmoothTicks).
double median5(const std::array<double, 5>& w) {
  std::array<double, 5> s = w;
  std::nth_element(s.begin(), s.begin() + 2, s.end());
  return s[2];
}

}  // namespace

const char* toString(FaultPhase phase) noexcept {
  switch (phase) {
    case FaultPhase::kBeforeReach: return "before_reach";
    case FaultPhase::kMidReach: return "mid_reach";
    case FaultPhase::kHold: return "hold";
  }
  return "unknown";
}

std::vector<FaultCase> faultCatalogue() {
  std::vector<FaultCase> cases;
  const char* ride = "no SAFE_STOP; the touch goes on (HOLD), then APPROACH with the board back at the target";
  cases.push_back(make("state_dropout_5ms", FaultKind::kStateDropout, FaultPhase::kHold, 0.0, 0.005, 0.0, ride));
  cases.push_back(make("state_dropout_20ms", FaultKind::kStateDropout, FaultPhase::kHold, 0.0, 0.020, 0.0, ride));
  cases.push_back(make("state_dropout_100ms", FaultKind::kStateDropout, FaultPhase::kHold, 0.0, 0.100, 0.0, ride));
  cases.push_back(make("state_duplicate", FaultKind::kStateDuplicate, FaultPhase::kHold, 0.0, 0.010, 0.0,
                       "a state whose stamp does not advance is ignored (the last command stands): no SAFE_STOP"));
  cases.push_back(make("state_out_of_order", FaultKind::kStateOutOfOrder, FaultPhase::kHold, 0.0, 0.010, 0.0,
                       "a state older than the last one is ignored (the last command stands): no SAFE_STOP"));
  {
    FaultCase c = make("torque_spike", FaultKind::kTorqueSpike, FaultPhase::kHold, 0.0, 0.002, 20.0,
                       "a 2 ms, 20 N m spike on joint 2's sensor: no SAFE_STOP, the hold goes on");
    c.fault.joint = 1;
    cases.push_back(c);
  }
  {
    FaultCase c = make("torque_bias", FaultKind::kTorqueBias, FaultPhase::kBeforeReach, 1.0, 0.6, 2.0,
                       "a 2 N m bias step on joint 4's sensor for 0.6 s with no hand: a false contact (HOLD, the board "
                       "holds stiff where it is) is allowed, no SAFE_STOP; APPROACH again after it");
    c.fault.joint = 3;
    cases.push_back(c);
  }
  cases.push_back(make("command_loss_20ms", FaultKind::kCommandLoss, FaultPhase::kHold, 0.0, 0.020, 0.0,
                       "the rig holds the last command (then zero torque once stale): no SAFE_STOP, the hold goes on"));
  cases.push_back(make("target_loss_mid_reach", FaultKind::kTargetLoss, FaultPhase::kMidReach, 0.0, 1.0, 0.0,
                       "the board holds at the last target (target stale after target_timeout_s) and the touch goes "
                       "on; APPROACH at the target when the stream returns"));
  cases.push_back(make("target_flood", FaultKind::kTargetFlood, FaultPhase::kBeforeReach, 1.0, 0.5, 100.0,
                       "100 target messages per tick (5 mm of noise): the board stays at the target, no SAFE_STOP"));
  {
    FaultCase c = make("map_restart", FaultKind::kMapRestart, FaultPhase::kBeforeReach, 1.0, 0.5, 0.0,
                       "no target while the map is gone: IDLE (the board holds where it is); APPROACH again after");
    c.must_see_mode_during = true;
    c.mode_during = Mode::kIdle;
    cases.push_back(c);
  }
  {
    // Not a layer fault: the user's own push, 150 N on the plateau (the window is the plateau).
    FaultCase c = make("user_push_150N", FaultKind::kBoardPush, FaultPhase::kHold, 0.0, kPushPlateau_s, 150.0,
                       "the user pushes 150 N (ISO/TS 15066 palm limit 140 N): the board yields along -n; contact "
                       "force under the 280 N transient cap, no SAFE_STOP");
    c.push_peak_N = 150.0;
    c.inject = false;
    c.must_yield = true;
    c.force_cap_N = 280.0;
    cases.push_back(c);
  }
  cases.push_back(make("board_side_hit", FaultKind::kBoardSideHit, FaultPhase::kBeforeReach, 1.2, 0.02, 100.0,
                       "100 N for 20 ms on the board's edge, in its plane: no SAFE_STOP, the board returns to the target"));
  cases.push_back(make("board_pull", FaultKind::kBoardPull, FaultPhase::kBeforeReach, 1.0, 0.5, 40.0,
                       "40 N pulling the board toward the user for 0.5 s: a collision (the board stops, compliant, and "
                       "holds: the pull is under collision_yield_N); a HOLD as it springs back is allowed; no SAFE_STOP; "
                       "back at the target after"));
  cases.push_back(make("time_jump_0_3s", FaultKind::kTimeJump, FaultPhase::kBeforeReach, 1.0, 0.0, 0.3,
                       "the clock jumps 0.3 s forward (within max_state_gap_s): a gap, a bounded step and the "
                       "observer restarts; no SAFE_STOP, the board stays at the target"));
  {
    // Beyond max_state_gap_s (0.5 s) a jump is confirmed by state_jump_confirm_states
    // consistent states (state_time.hpp): the controller cannot tell it from a broken clock
    // and stops; ~reset_fault resumes on the new clock (test_state_time).
    FaultCase c = make("time_jump_1s", FaultKind::kTimeJump, FaultPhase::kBeforeReach, 1.0, 0.0, 1.0,
                       "the clock jumps 1 s forward (beyond max_state_gap_s): confirmed after 5 states, SAFE_STOP "
                       "holding the arm (kStateTimeJump); the operator's ~reset_fault resumes on the new clock");
    c.safe_stop_allowed = true;  // and the operator's reset, after which the board is back at the target
    cases.push_back(c);
  }
  return cases;
}

FaultOutcome runFaultCase(const FaultCase& c, const ClosedLoopConfig& config, const hwall::model::RobotModel& model,
                          std::shared_ptr<const hwall::map::ReachabilityLookup> map) {
  Scenario scenario = touchScenario(c.push_peak_N);
  FaultOutcome out;
  out.name = c.name;
  out.fault_start_s = phaseStart_s(scenario, c.phase) + c.fault.start_s;
  out.fault_end_s = out.fault_start_s + (c.fault.kind == FaultKind::kTimeJump ? config.rig.time_step_s : c.fault.duration_s);
  ClosedLoopConfig cfg = config;
  cfg.faults = FaultSchedule{};
  if (c.inject) {
    ScriptedFault f = c.fault;
    f.start_s = out.fault_start_s;
    cfg.faults.faults.push_back(f);
  }
  const double duration_s = scenario.duration_s();
  ClosedLoop loop(cfg, model, std::move(map), std::move(scenario));
  HapticTarget target;
  target.kind = hwall::control::TargetKind::kStaticWall;
  target.target_id = 1;
  target.wall_yaw_rad = 0.0;
  target.p_BaseContact_m = kContact_Base_m;
  loop.streamTarget(target);

  std::array<double, 5> window{};
  std::size_t filled = 0;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), n0 = Eigen::Vector3d::UnitX();
  bool p0_set = false;
  const double eval_end_s = out.fault_end_s + kAfter_s;
  double safe_stop_since_s = 0.0;
  while (!loop.finished() && loop.time_s() < duration_s + 1.0) {
    loop.tick();
    ++out.ticks;
    const hwall::control::ControllerStatus& st = loop.status();
    const LoopTruth& truth = loop.truth();
    const double t = truth.t_s;
    out.modes_seen.insert(st.mode);
    if (st.mode == Mode::kSafeStop && !out.safe_stop) {
      out.safe_stop = true;
      out.safe_stop_fault = st.fault;
      safe_stop_since_s = t;
    }
    // Where SAFE_STOP is the documented reaction, the operator resets it 0.5 s later (the
    // node's ~reset_fault); recovery is then judged as for every other case.
    if (c.safe_stop_allowed && st.mode == Mode::kSafeStop && t - safe_stop_since_s >= kOperatorReset_s) {
      if (loop.resetFault()) ++out.operator_resets;
      safe_stop_since_s = t;
    }
    window[filled++ % window.size()] = truth.f_perp_N;
    const bool in_fault = t >= out.fault_start_s && t < out.fault_end_s + 0.02;
    if (in_fault) out.modes_during_fault.insert(st.mode);
    if (t >= out.fault_start_s && !p0_set) {
      p0 = truth.X_BasePanel.translation();
      n0 = truth.X_BasePanel.linear().col(2);
      p0_set = true;
    }
    if (t >= out.fault_start_s && t <= eval_end_s) {
      const double f_palm_N = filled >= window.size() ? median5(window) : truth.f_perp_N;
      out.peak_contact_N = std::max(out.peak_contact_N, f_palm_N + std::max(0.0, truth.f_perp_scripted_N));
      out.peak_board_speed_mps = std::max(out.peak_board_speed_mps, truth.v_BasePanel_mps.norm());
      out.yield_m = std::max(out.yield_m, -n0.dot(truth.X_BasePanel.translation() - p0));
    }
  }
  const hwall::control::ControllerStatus& st = loop.status();
  out.end_mode = st.mode;
  out.end_fault = st.fault;
  out.end_arrived = st.board_arrived;
  out.counters = loop.faultCounters();
  out.recovered = out.end_mode == c.end_mode && out.end_arrived && out.end_fault == Fault::kNone;

  std::string failed;
  const auto fail = [&](const std::string& why) { failed += (failed.empty() ? "" : "; ") + why; };
  if (out.safe_stop && !c.safe_stop_allowed)
    fail(std::string("SAFE_STOP (") + hwall::control::toString(out.safe_stop_fault) + ")");
  if (!(out.peak_contact_N <= c.force_cap_N)) {
    std::ostringstream s;
    s << "peak contact force " << out.peak_contact_N << " N > cap " << c.force_cap_N << " N";
    fail(s.str());
  }
  if (c.must_yield && !(out.yield_m >= kYieldMin_m)) {
    std::ostringstream s;
    s << "the board yielded " << 1e3 * out.yield_m << " mm < " << 1e3 * kYieldMin_m << " mm";
    fail(s.str());
  }
  if (c.must_see_mode_during && !out.modes_during_fault.count(c.mode_during))
    fail(std::string("never ") + hwall::control::toString(c.mode_during) + " during the fault");
  if (!out.recovered) {
    std::ostringstream s;
    s << "not recovered: end mode " << hwall::control::toString(out.end_mode) << " (documented "
      << hwall::control::toString(c.end_mode) << "), arrived " << out.end_arrived << ", fault "
      << hwall::control::toString(out.end_fault);
    fail(s.str());
  }
  out.failed = failed;
  out.handled = failed.empty();
  return out;
}

}  // namespace hwall::sim
