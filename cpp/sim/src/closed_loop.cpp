#include "hwall/sim/closed_loop.hpp"

#include <cmath>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <time.h>

#include <chrono>
#include <stdexcept>
#include <utility>

#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_dynamics.hpp"

namespace hwall::sim {
namespace {

// The board's body in the rig (the URDF's board_link, a 0.4 x 0.3 x 0.005 m box).
constexpr const char* kBoardBody = "board_link";
constexpr double kBoardHalfLength_m = 0.2;

std::shared_ptr<const hwall::map::ReachabilityLookup> loadMap(const std::string& path) {
  if (path.empty()) {
    throw std::invalid_argument("ClosedLoop: map_path is empty; give a reachability map (maps/iiwa7_board_roll_fixed.hwmap)");
  }
  return std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(path));
}

// The calling thread's clocks and counters, read before and after a control-thread call.
struct ThreadMark {
  timespec cpu{};
  std::chrono::steady_clock::time_point wall;
  rusage usage{};
  static ThreadMark now() {
    ThreadMark m;
    getrusage(RUSAGE_THREAD, &m.usage);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &m.cpu);
    m.wall = std::chrono::steady_clock::now();
    return m;
  }
  static ThreadMark endNow() {  // the clocks first, then the counters: the reverse of now()
    ThreadMark m;
    m.wall = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &m.cpu);
    getrusage(RUSAGE_THREAD, &m.usage);
    return m;
  }
};

// The calling thread to SCHED_FIFO at `priority` (> 0) or back to SCHED_OTHER (0); false if refused.
bool setThreadFifo(int priority) {
  sched_param param{};
  param.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &param) == 0;
}

// Adds the interval [a, b] to the cost.
void addInterval(const ThreadMark& a, const ThreadMark& b, TickCost& c, double& cpu_us_out) {
  cpu_us_out = 1e6 * static_cast<double>(b.cpu.tv_sec - a.cpu.tv_sec) + 1e-3 * static_cast<double>(b.cpu.tv_nsec - a.cpu.tv_nsec);
  c.cpu_us += cpu_us_out;
  c.wall_us += std::chrono::duration<double, std::micro>(b.wall - a.wall).count();
  c.minor_faults += b.usage.ru_minflt - a.usage.ru_minflt;
  c.major_faults += b.usage.ru_majflt - a.usage.ru_majflt;
  c.voluntary_switches += b.usage.ru_nvcsw - a.usage.ru_nvcsw;
  c.involuntary_switches += b.usage.ru_nivcsw - a.usage.ru_nivcsw;
}

}  // namespace

ClosedLoop::ClosedLoop(const ClosedLoopConfig& config, std::optional<Scenario> user)
    : ClosedLoop(config, hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path), loadMap(config.map_path),
                 std::move(user)) {}

ClosedLoop::ClosedLoop(const ClosedLoopConfig& config, const hwall::model::RobotModel& model,
                       std::shared_ptr<const hwall::map::ReachabilityLookup> map, std::optional<Scenario> user)
    : config_(config),
      rig_(config.rig),
      user_(user ? std::make_unique<SimulatedUser>(std::move(*user)) : nullptr),
      model_(model),
      map_(std::move(map)),
      controller_(model_, map_, config.controller),
      faults_(config.faults, model_.numJoints()) {
  if (!(config.target_period_s > 0.0)) {
    throw std::invalid_argument("ClosedLoop: target_period_s must be > 0 (e.g. 0.01 for 100 Hz)");
  }
  // One update per physics step, as the nodes run (session.launch sets the controller's tick_s
  // from the sim's time_step_s): a tick that differs would integrate the wrong period.
  if (std::abs(config.controller.tick_s - config.rig.time_step_s) > 1e-12) {
    throw std::invalid_argument("ClosedLoop: controller.tick_s (" + std::to_string(config.controller.tick_s) +
                                " s) must equal rig.time_step_s (" + std::to_string(config.rig.time_step_s) +
                                " s): the controller updates once per physics step");
  }
  if (user_) user_->addTo(*rig_.world());
  base_body_ = rig_.skeleton()->getBodyNode(model_.baseFrame());
  panel_body_ = rig_.skeleton()->getBodyNode(model_.tipFrame());
  if (base_body_ == nullptr || panel_body_ == nullptr) {
    throw std::runtime_error("ClosedLoop: the rig's skeleton lacks '" + model_.baseFrame() + "' or '" +
                             model_.tipFrame() + "'");
  }
  state_.q_rad = rig_.state().q_rad;
  state_.qdot_rad_s = rig_.state().qdot_rad_s;
  state_.tau_measured_Nm = rig_.state().tau_measured_Nm;
  state_.t_s = rig_.state().time_s;
  controller_.start(state_);
  last_seen_t_s_ = state_.t_s;
  // Until the first update the drives hold the arm with the model's gravity torques, as a
  // driver does before the controller's torque stream starts.
  hwall::model::DynamicsData dyn(model_, config.controller.observer.g_Base_m_s2);
  tau_Nm_ = hwall::model::gravityTorques(model_, dyn, state_.q_rad);
  update_us_.reserve(config.expected_ticks);
  update_cpu_us_.reserve(config.expected_ticks);
  if (config.realtime_calls_priority > 0) {
    realtime_granted_ = setThreadFifo(config.realtime_calls_priority);
    if (realtime_granted_) setThreadFifo(0);
  }
  readTruth();
}

ClosedLoop::~ClosedLoop() = default;

void ClosedLoop::streamTarget(const hwall::control::HapticTarget& target) {
  target_ = target;
  streaming_ = true;
  next_target_s_ = rig_.time_s();
}

void ClosedLoop::streamTargetNow(const hwall::control::HapticTarget& target) {
  target_ = target;
  streaming_ = true;
  controller_.setTarget(target_, state_.t_s);
  next_target_s_ = state_.t_s + config_.target_period_s;
}

void ClosedLoop::sendTargetNow(const hwall::control::HapticTarget& target) {
  streaming_ = false;
  controller_.setTarget(target, state_.t_s);
}

void ClosedLoop::applyExternalForce(const std::string& body, const Eigen::Vector3d& f_World_N,
                                    const Eigen::Vector3d& p_Body_m) {
  rig_.applyExternalForce(body, f_World_N, p_Body_m);
}

void ClosedLoop::applyBoardFaults(double t_s) {
  f_World_scripted_N_.setZero();
  if (faults_.empty()) return;
  const Eigen::Isometry3d& X_WorldPanel = panel_body_->getWorldTransform();
  const Eigen::Vector3d n_World = X_WorldPanel.linear().col(2);  // the board's normal, toward the user
  const double push_N = faults_.magnitude(FaultKind::kBoardPush, t_s);
  const double pull_N = faults_.magnitude(FaultKind::kBoardPull, t_s);
  const double hit_N = faults_.magnitude(FaultKind::kBoardSideHit, t_s);
  if (push_N > 0.0 || pull_N > 0.0) {
    const Eigen::Vector3d f = (pull_N - push_N) * n_World;
    rig_.applyExternalForce(kBoardBody, f);
    f_World_scripted_N_ += f;
  }
  if (hit_N > 0.0) {
    // The +x end of board_link (its long side, 0.4 m: the URDF's box), pushed toward the centre.
    const Eigen::Isometry3d& X_WorldBoard = rig_.skeleton()->getBodyNode(kBoardBody)->getWorldTransform();
    const Eigen::Vector3d f = -hit_N * X_WorldBoard.linear().col(0);
    rig_.applyExternalForce(kBoardBody, f, Eigen::Vector3d(kBoardHalfLength_m, 0.0, 0.0));
    f_World_scripted_N_ += f;
  }
  if (push_N > 0.0 || pull_N > 0.0 || hit_N > 0.0) ++counters_.force_ticks;
}

void ClosedLoop::sendTarget(const hwall::control::HapticTarget& target, double t_seen_s) {
  sent_target_ = target;
  // prepareTarget is the node's target thread's (map lookups, door geometry): not timed;
  // applyTarget is the control thread's and part of the tick's cost.
  const hwall::control::PreparedTarget prepared = controller_.prepareTarget(target);
  if (realtime_granted_) setThreadFifo(config_.realtime_calls_priority);
  const ThreadMark begin = ThreadMark::now();
  controller_.applyTarget(prepared, t_seen_s);
  const ThreadMark end = ThreadMark::endNow();
  if (realtime_granted_) setThreadFifo(0);
  double cpu_us = 0.0;
  addInterval(begin, end, pending_, cpu_us);
  pending_.apply_cpu_us += cpu_us;
  ++pending_.targets_applied;
  if (target.target_id != last_target_id_ || target.kind != last_target_kind_) pending_.target_changed = true;
  last_target_id_ = target.target_id;
  last_target_kind_ = target.kind;
}

void ClosedLoop::tick(const std::function<void(hwall::control::RobotState&)>& corrupt) {
  const double t_begin_s = rig_.time_s();
  if (user_) user_->preStep(t_begin_s);
  applyBoardFaults(t_begin_s);
  // The last update's command goes to the rig once (the rig holds and ages it, as its command
  // link says) unless the fault layer loses it on the way.
  if (command_pending_) {
    if (faults_.active(FaultKind::kCommandLoss, t_begin_s)) ++counters_.commands_lost;
    else rig_.setJointTorqueCommand(tau_Nm_);
    command_pending_ = false;
  }
  const RigState& s = rig_.step();
  if (user_) user_->postStep(*rig_.world());
  readTruth();  // the world after the step (nothing moves it again this tick)
  state_.t_s = s.time_s;
  state_.q_rad = s.q_rad;
  state_.qdot_rad_s = s.qdot_rad_s;
  state_.tau_measured_Nm = s.tau_measured_Nm;
  const double t_s = state_.t_s;
  // The clock the controller sees (a time_jump moves it; the rig's own time runs on).
  counters_.time_offset_s = faults_.timeOffset_s(t_s);
  const double t_seen_s = t_s + counters_.time_offset_s;
  state_seen_ = !faults_.active(FaultKind::kStateDropout, t_s);
  // Target messages carry the time of the controller's last state (the node stamps them so).
  const double t_target_s = state_seen_ ? t_seen_s : last_seen_t_s_;
  // A target message arrives between two robot states (ROS callbacks run before the tick).
  target_sent_ = streaming_ && t_s >= next_target_s_ - 1e-9;
  if (target_sent_) {
    next_target_s_ += config_.target_period_s;
    if (faults_.active(FaultKind::kTargetLoss, t_s)) {
      ++counters_.targets_lost;
      target_sent_ = false;
    } else if (faults_.active(FaultKind::kMapRestart, t_s)) {
      ++counters_.targets_blanked;
      sendTarget(hwall::control::HapticTarget{}, t_target_s);
    } else {
      sendTarget(target_, t_target_s);
    }
  }
  const int flood = static_cast<int>(faults_.magnitude(FaultKind::kTargetFlood, t_s));
  for (int i = 0; i < flood; ++i) {
    // Copies of the streamed target whose contact point wanders by up to 5 mm (a VR side
    // resending a noisy prediction as fast as it can).
    hwall::control::HapticTarget noisy = target_;
    const double phase = 0.7 * static_cast<double>(flood_count_++);
    noisy.p_BaseContact_m += 0.005 * Eigen::Vector3d(std::sin(phase), std::cos(1.3 * phase), 0.5 * std::sin(2.1 * phase));
    sendTarget(noisy, t_target_s);
    ++counters_.targets_flooded;
  }
  if (user_ && config_.hand_from_truth) {
    // The hand from the simulator's truth of this step (the simulated rig's /hwall/user with
    // tracking:=truth).
    hwall::control::UserHand hand;
    hand.t_s = t_seen_s;
    hand.tracked = true;
    hand.p_BaseHand_m = truth_.p_BasePalm_m;
    hand.v_BaseHand_mps = truth_.v_BasePalm_mps;
    controller_.setUserHand(hand);
  }
  if (!state_seen_) {
    // No state reaches the controller: no update, no new command (the rig ages the last one).
    ++counters_.states_dropped;
    return;
  }
  const hwall::control::RobotState* seen = &state_;
  if (corrupt || !faults_.empty()) {
    seen_ = state_;
    seen_.t_s = t_seen_s;
    if (faults_.sensorFaultActive(t_s)) {
      faults_.addSensorFaults(t_s, seen_.tau_measured_Nm);
      ++counters_.sensor_ticks;
    }
    if (corrupt) corrupt(seen_);
    seen = &seen_;
  }
  TickCost cost = pending_;
  pending_ = TickCost{};
  cost.t_s = t_s;
  cost.tick = tick_count_++;
  cost.mode_before = controller_.status().mode;
  const std::uint32_t gaps_before = controller_.status().timing.gaps;
  if (realtime_granted_) setThreadFifo(config_.realtime_calls_priority);
  const ThreadMark begin = ThreadMark::now();
  const Eigen::VectorXd* tau = &controller_.update(*seen);
  const ThreadMark end = ThreadMark::endNow();
  if (realtime_granted_) setThreadFifo(0);
  double update_cpu_us = 0.0;
  addInterval(begin, end, cost, update_cpu_us);
  cost.mode_after = controller_.status().mode;
  cost.gap = controller_.status().timing.gaps != gaps_before;
  // The tick's own work (the header): the wall time of a tick that blocked, else its CPU time.
  const bool blocked = cost.voluntary_switches > 0 || cost.major_faults > 0;
  cost.own_work_us = blocked ? cost.wall_us : cost.cpu_us;
  last_update_us_ = cost.wall_us;
  last_update_cpu_us_ = cost.cpu_us;
  last_cost_ = cost;
  if (cost.voluntary_switches == 0 && cost.involuntary_switches == 0)
    max_unswitched_cpu_us_ = std::max(max_unswitched_cpu_us_, cost.cpu_us);
  if (worst_count_ < kWorstTicks || cost.cpu_us > worst_costs_[kWorstTicks - 1].cpu_us) {
    std::size_t i = std::min(worst_count_, kWorstTicks - 1);
    for (; i > 0 && worst_costs_[i - 1].cpu_us < cost.cpu_us; --i) worst_costs_[i] = worst_costs_[i - 1];
    worst_costs_[i] = cost;
    worst_count_ = std::min(worst_count_ + 1, kWorstTicks);
  }
  controller_.noteUpdateWork(1e-6 * cost.own_work_us);
  if (config_.keep_update_times) {
    update_us_.push_back(last_update_us_);
    update_cpu_us_.push_back(last_update_cpu_us_);
  }
  if (faults_.active(FaultKind::kStateDuplicate, t_s)) {
    tau = &controller_.update(*seen);  // the same message delivered twice
    ++counters_.states_duplicated;
  }
  if (faults_.active(FaultKind::kStateOutOfOrder, t_s) && have_prev_seen_) {
    tau = &controller_.update(prev_seen_);  // the previous state arriving late, after this one
    ++counters_.states_reordered;
  }
  last_seen_t_s_ = seen->t_s;
  prev_seen_ = *seen;
  have_prev_seen_ = true;
  tau_Nm_ = *tau;
  command_pending_ = true;
}

bool ClosedLoop::finished() const { return user_ != nullptr && user_->finished(rig_.time_s()); }

Eigen::Vector3d ClosedLoop::worldFromBase(const Eigen::Vector3d& p_Base_m) const {
  return base_body_->getWorldTransform() * p_Base_m;
}

void ClosedLoop::readTruth() {
  const Eigen::Isometry3d X_BaseWorld = base_body_->getWorldTransform().inverse();
  truth_.t_s = rig_.time_s();
  truth_.X_BasePanel = X_BaseWorld * panel_body_->getWorldTransform();
  truth_.v_BasePanel_mps = X_BaseWorld.linear() * panel_body_->getLinearVelocity();
  if (user_) {
    const UserTruth& u = user_->truth();
    truth_.f_Base_onBoard_N = X_BaseWorld.linear() * u.f_World_onBoard;
    truth_.palm_on_board = u.in_contact;
    truth_.p_BasePalm_m = X_BaseWorld * u.X_WorldPalm.translation();
    truth_.v_BasePalm_mps = X_BaseWorld.linear() * u.v_WorldPalm;
    truth_.forearm_on_board = u.forearm_on_board;
    truth_.f_Base_forearmOnBoard_N = X_BaseWorld.linear() * u.f_World_forearmOnBoard;
  }
  truth_.f_perp_N = -truth_.X_BasePanel.linear().col(2).dot(truth_.f_Base_onBoard_N);
  truth_.f_Base_scripted_N = X_BaseWorld.linear() * f_World_scripted_N_;
  truth_.f_perp_scripted_N = -truth_.X_BasePanel.linear().col(2).dot(truth_.f_Base_scripted_N);
}

}  // namespace hwall::sim
