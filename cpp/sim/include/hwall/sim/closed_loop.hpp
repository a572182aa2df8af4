// The closed loop in one process, without ROS: the DART rig (RigWorld), optionally a
// simulated user (SimulatedUser from a scenario), the haptic controller on the rig's URDF
// model and a reachability map, and a stand-in for the VR side that repeats the current
// target at a fixed period (100 Hz). The benchmarks (bench/haptic_controller.cpp and the
// other rig benches) and the controller's closed-loop tests (tests/cpp/
// test_haptic_controller.cpp) all run this one loop; the rig's configuration normally comes
// from the demo's launch_ros1/config/sim.yaml (rig_world_yaml.hpp).
//
// One tick is one cycle of the real robot's 1 kHz loop:
//   user.preStep(t); rig.setJointTorqueCommand(tau); rig.step(); user.postStep(world);
//   state -> (the streamed target, if due) -> the palm from DART's truth (setUserHand, as the
//   simulated rig's /hwall/user with tracking:=truth; config.hand_from_truth false: the caller's
//   hand instead) -> controller.update(state) -> tau
// so the torque computed from the state after step k acts during step k + 1 (one tick of
// command delay, like the robot's). Only the controller's control-thread calls are timed
// (the node's control thread makes the same ones: applyTarget() of the targets that arrived
// and update(); prepareTarget() runs on the node's target thread and is not timed here): their
// wall time (steady_clock, preemption by other processes included), the thread's CPU time
// (CLOCK_THREAD_CPUTIME_ID, which preemption does not inflate) and what the thread met meanwhile
// (getrusage(RUSAGE_THREAD): page faults, voluntary and involuntary context switches): TickCost.
//
// The controller's deadline monitor (noteUpdateWork) gets the tick's own work: its wall time
// if the thread blocked during the calls (a voluntary context switch or a page fault with I/O),
// else its CPU time. The loop is not real-time (faster than real time on a shared machine,
// nobody waits on the wall clock): while a thread that did not block is not running, something
// else has its CPU (another process, an interrupt, the hypervisor: a vCPU the host pauses shows
// no context switch at all in the guest), and that is the machine's time, while a tick that
// blocked (a major page fault, a lock)
// or simply computed too long is a miss of its own (docs/controller.md, "Real-time contract").
//
//   ClosedLoop loop(config, scenario);   // or without a user: ClosedLoop loop(config);
//   loop.streamTarget(target);           // sent at the next tick, then every target_period_s
//   while (!loop.finished()) { loop.tick(); read loop.truth(), loop.status(); }
//
// With config.faults (fault_injection.hpp) the loop injects the scheduled faults: it withholds,
// repeats or reorders the states the controller sees, edits their torque readings and stamps,
// drops commands on their way to the rig, drops, blanks or floods the target stream and pushes
// the board; faultCounters() says what it did.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/fault_injection.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace dart::dynamics {
class BodyNode;
}

namespace hwall::sim {

// The control-thread calls of one tick (applyTarget of the targets that arrived, update()).
struct TickCost {
  double t_s = 0.0;             // the state's time (the rig's)
  double cpu_us = 0.0;          // thread CPU time of the calls
  double wall_us = 0.0;         // steady_clock over the same calls
  double apply_cpu_us = 0.0;    // of it, applyTarget's
  double own_work_us = 0.0;     // what the deadline monitor got (above: wall if it blocked, else CPU)
  long minor_faults = 0;        // page faults during the calls (no I/O)
  long major_faults = 0;        // ... with I/O
  long voluntary_switches = 0;  // the thread blocked
  long involuntary_switches = 0;  // the scheduler preempted it
  int targets_applied = 0;
  bool target_changed = false;  // an applied target had another id or kind than the last one
  hwall::control::Mode mode_before = hwall::control::Mode::kIdle;
  hwall::control::Mode mode_after = hwall::control::Mode::kIdle;
  bool gap = false;             // update() took the period for a gap (observer restart)
  long tick = 0;                // its index since the loop's construction
};

struct ClosedLoopConfig {
  RigWorldConfig rig;                            // e.g. loadRigWorldConfigFile(".../sim.yaml", ...)
  hwall::control::ControllerConfig controller;  // the shipped defaults unless a caller says otherwise
  std::string map_path;                          // the reachability map (maps/*.hwmap); unused when a map is given
  double target_period_s = 0.01;                 // the VR side's 100 Hz
  std::size_t expected_ticks = 0;                // reserve for the update() timings
  // false: updateDurations_us()/updateCpuTimes_us() stay empty (a long soak's memory stays
  // flat); lastUpdate_us()/lastUpdateCpu_us() still hold the last tick's.
  bool keep_update_times = true;
  // > 0: the controller's calls of each tick run at this SCHED_FIFO priority (the thread goes
  // back to SCHED_OTHER for the physics), as the node's control thread runs them
  // (docs/nodes.md, "Real-time scheduling"): a benchmark on a shared machine then times the
  // controller's work, not the other processes' that would preempt it. If the process may not,
  // the loop runs on without (realtimeCallsGranted() says so). 0 (default): no change.
  int realtime_calls_priority = 0;
  // Scripted faults (fault_injection.hpp; none by default). Validated by the constructor.
  FaultSchedule faults;
  // true: every tick hands the controller the palm from DART's truth (setUserHand), as
  // hwall_sim_node's /hwall/user with tracking:=truth. false: the loop hands it nothing and
  // the caller does (controller().setUserHand between ticks: a tracker's output when its
  // latency is over, bench/tracked_loop.cpp).
  bool hand_from_truth = true;
};

// Ground truth after a tick, in the robot base frame (iiwa_link_0), from DART.
struct LoopTruth {
  double t_s = 0.0;
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();  // DART's panel frame
  Eigen::Vector3d v_BasePanel_mps = Eigen::Vector3d::Zero();      // its linear velocity
  Eigen::Vector3d f_Base_onBoard_N = Eigen::Vector3d::Zero();     // the palm's force on the board
  double f_perp_N = 0.0;      // -n . f with n the true board normal: positive into the board
  bool palm_on_board = false; // any palm-board contact in the last step
  Eigen::Vector3d p_BasePalm_m = Eigen::Vector3d::Zero();         // the palm (zero without a user)
  Eigen::Vector3d v_BasePalm_mps = Eigen::Vector3d::Zero();       // its velocity
  // The user's forearm (its collision body, user.hpp) on the board in the last step, and its force.
  bool forearm_on_board = false;
  Eigen::Vector3d f_Base_forearmOnBoard_N = Eigen::Vector3d::Zero();
  // The fault layer's scripted force on the board during the last step (board_push, _pull,
  // _side_hit; zero without one), and its part along -n (into the board, as f_perp_N).
  Eigen::Vector3d f_Base_scripted_N = Eigen::Vector3d::Zero();
  double f_perp_scripted_N = 0.0;
};

class ClosedLoop {
 public:
  // Loads the URDF (the controller's model) and config.map_path. Throws what the parts throw
  // (bad config, missing files).
  explicit ClosedLoop(const ClosedLoopConfig& config, std::optional<Scenario> user = std::nullopt);
  // With a model and map already loaded (tests that build many loops share them).
  ClosedLoop(const ClosedLoopConfig& config, const hwall::model::RobotModel& model,
             std::shared_ptr<const hwall::map::ReachabilityLookup> map, std::optional<Scenario> user = std::nullopt);
  ~ClosedLoop();
  ClosedLoop(const ClosedLoop&) = delete;
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  // The VR side's stream: `target` at the next tick and then every target_period_s.
  void streamTarget(const hwall::control::HapticTarget& target);
  // The same, but the first message goes to the controller now (before the next tick, at
  // the current state's time), the next one target_period_s later.
  void streamTargetNow(const hwall::control::HapticTarget& target);
  // What the stream sends from its next message on, its timing unchanged (a moving point).
  void changeStreamedTarget(const hwall::control::HapticTarget& target) { target_ = target; }
  // Ends the stream; then one message now.
  void stopStream() { streaming_ = false; }
  void sendTargetNow(const hwall::control::HapticTarget& target);

  // An extra force on a rig body for the next tick only (world frame, at p_Body_m in the body).
  void applyExternalForce(const std::string& body, const Eigen::Vector3d& f_World_N,
                          const Eigen::Vector3d& p_Body_m = Eigen::Vector3d::Zero());

  // One period. `corrupt` (optional) edits a copy of the state before the controller sees it
  // (a bad driver); the rig itself is untouched.
  void tick(const std::function<void(hwall::control::RobotState&)>& corrupt = {});
  // Replaces the torque command of the last update (it acts during the next tick).
  void overrideTorqueCommand(const Eigen::VectorXd& tau_Nm) {
    tau_Nm_ = tau_Nm;
    command_pending_ = true;
  }

  // The operator's reset of a SAFE_STOP (HapticController::resetFault).
  bool resetFault() { return controller_.resetFault(); }
  // The operator moves the arm (brakes released, by hand) to q at rest; the controller sees
  // it in the next state.
  void moveArm(const Eigen::VectorXd& q_rad) { rig_.reset(q_rad); }

  // Whether the user's scenario is over (never without a user).
  bool finished() const;
  // Whether the last tick passed the streamed target to the controller (before its update).
  bool targetSent() const { return target_sent_; }
  const hwall::control::HapticTarget& target() const { return target_; }
  // The message the last tick sent when targetSent() (the streamed target, or "no target"
  // during a map_restart fault).
  const hwall::control::HapticTarget& sentTarget() const { return sent_target_; }
  const Eigen::VectorXd& torqueCommand_Nm() const { return tau_Nm_; }
  double time_s() const { return rig_.time_s(); }
  const LoopTruth& truth() const { return truth_; }
  // The state the controller saw last (corrupted or not: see lastSeenTime_s) is not kept;
  // this is the rig's state as measured.
  const hwall::control::RobotState& state() const { return state_; }
  double lastSeenTime_s() const { return last_seen_t_s_; }
  hwall::control::HapticController& controller() { return controller_; }
  const hwall::control::HapticController& controller() const { return controller_; }
  const hwall::control::ControllerStatus& status() const { return controller_.status(); }
  bool hasUser() const { return user_ != nullptr; }
  const SimulatedUser& user() const { return *user_; }
  const RigWorld& rig() const { return rig_; }
  const hwall::map::ReachabilityLookup& map() const { return *map_; }
  const hwall::model::RobotModel& model() const { return model_; }
  const ClosedLoopConfig& config() const { return config_; }
  const std::vector<double>& updateDurations_us() const { return update_us_; }
  const std::vector<double>& updateCpuTimes_us() const { return update_cpu_us_; }
  double lastUpdate_us() const { return last_update_us_; }
  double lastUpdateCpu_us() const { return last_update_cpu_us_; }
  // The last tick's control-thread cost, and the one with the largest CPU time since the
  // construction or clearWorstTick().
  const TickCost& lastTickCost() const { return last_cost_; }
  const TickCost& worstTickCost() const { return worst_costs_[0]; }
  // The kWorstTicks ticks of the largest CPU time, largest first (fewer while fewer ticks ran).
  static constexpr std::size_t kWorstTicks = 16;
  // The largest CPU time of a tick whose thread was not switched out (no context switch).
  double maxUnswitchedCpu_us() const { return max_unswitched_cpu_us_; }
  // Whether config.realtime_calls_priority was granted (false if not asked or refused).
  bool realtimeCallsGranted() const { return realtime_granted_; }
  std::vector<TickCost> worstTickCosts() const {
    return {worst_costs_.begin(), worst_costs_.begin() + static_cast<std::ptrdiff_t>(worst_count_)};
  }
  const FaultInjector& faults() const { return faults_; }
  const FaultCounters& faultCounters() const { return counters_; }
  // Whether the controller got a state (and so sent a command) in the last tick.
  bool stateSeen() const { return state_seen_; }
  // Where a base-frame point is in the world (the user's scripts are in the world frame).
  Eigen::Vector3d worldFromBase(const Eigen::Vector3d& p_Base_m) const;

 private:
  void readTruth();
  void applyBoardFaults(double t_s);
  void sendTarget(const hwall::control::HapticTarget& target, double t_seen_s);

  ClosedLoopConfig config_;
  RigWorld rig_;
  std::unique_ptr<SimulatedUser> user_;
  hwall::model::RobotModel model_;
  std::shared_ptr<const hwall::map::ReachabilityLookup> map_;
  hwall::control::HapticController controller_;
  dart::dynamics::BodyNode* base_body_ = nullptr;
  dart::dynamics::BodyNode* panel_body_ = nullptr;
  hwall::control::RobotState state_;
  hwall::control::RobotState seen_;  // the corrupted copy (kept to reuse its storage)
  hwall::control::HapticTarget target_;
  hwall::control::HapticTarget sent_target_;
  bool streaming_ = false;
  double next_target_s_ = 0.0;
  bool target_sent_ = false;
  double last_seen_t_s_ = 0.0;
  Eigen::VectorXd tau_Nm_;
  std::vector<double> update_us_;
  std::vector<double> update_cpu_us_;
  LoopTruth truth_;
  FaultInjector faults_;
  FaultCounters counters_;
  hwall::control::RobotState prev_seen_;  // the state the controller saw the tick before (out_of_order)
  bool have_prev_seen_ = false;
  bool command_pending_ = true;  // a command the rig has not been sent yet
  bool state_seen_ = false;
  std::uint32_t flood_count_ = 0;
  double last_update_us_ = 0.0;
  double last_update_cpu_us_ = 0.0;
  TickCost pending_;      // the applyTarget calls of this tick, before update()
  TickCost last_cost_;
  std::array<TickCost, kWorstTicks> worst_costs_{};
  std::size_t worst_count_ = 0;
  double max_unswitched_cpu_us_ = 0.0;
  bool realtime_granted_ = false;
  std::uint32_t last_target_id_ = 0;
  hwall::control::TargetKind last_target_kind_ = hwall::control::TargetKind::kNone;
  long tick_count_ = 0;
  Eigen::Vector3d f_World_scripted_N_ = Eigen::Vector3d::Zero();
};

}  // namespace hwall::sim
