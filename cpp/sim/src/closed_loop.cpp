#include "hwall/sim/closed_loop.hpp"

#include <cmath>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <time.h>

#include <chrono>
#include <stdexcept>
#include <utility>

#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_dynamics.hpp"

namespace hwall::sim {
namespace {

std::shared_ptr<const hwall::map::ReachabilityLookup> loadMap(const std::string& path) {
  if (path.empty()) {
    throw std::invalid_argument("ClosedLoop: map_path is empty; give a reachability map (maps/iiwa7_board_roll_fixed.hwmap)");
  }
  return std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(path));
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
      controller_(model_, map_, config.controller) {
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

void ClosedLoop::tick(const std::function<void(hwall::control::RobotState&)>& corrupt) {
  if (user_) user_->preStep(rig_.time_s());
  rig_.setJointTorqueCommand(tau_Nm_);
  const RigState& s = rig_.step();
  if (user_) user_->postStep(*rig_.world());
  readTruth();  // the world after the step (nothing moves it again this tick)
  state_.t_s = s.time_s;
  state_.q_rad = s.q_rad;
  state_.qdot_rad_s = s.qdot_rad_s;
  state_.tau_measured_Nm = s.tau_measured_Nm;
  // A target message arrives between two robot states (ROS callbacks run before the tick).
  target_sent_ = streaming_ && state_.t_s >= next_target_s_ - 1e-9;
  if (target_sent_) {
    controller_.setTarget(target_, state_.t_s);
    next_target_s_ += config_.target_period_s;
  }
  if (user_) {
    // The hand from the simulator's truth of this step (the simulated rig's /hwall/user
    // until the depth-camera tracker exists).
    hwall::control::UserHand hand;
    hand.t_s = state_.t_s;
    hand.tracked = true;
    hand.p_BaseHand_m = truth_.p_BasePalm_m;
    hand.v_BaseHand_mps = truth_.v_BasePalm_mps;
    controller_.setUserHand(hand);
  }
  const hwall::control::RobotState* seen = &state_;
  if (corrupt) {
    seen_ = state_;
    corrupt(seen_);
    seen = &seen_;
  }
  timespec cpu_begin{}, cpu_end{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_begin);
  const auto begin = std::chrono::steady_clock::now();
  const Eigen::VectorXd& tau = controller_.update(*seen);
  const auto end = std::chrono::steady_clock::now();
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_end);
  update_us_.push_back(std::chrono::duration<double, std::micro>(end - begin).count());
  update_cpu_us_.push_back(1e6 * static_cast<double>(cpu_end.tv_sec - cpu_begin.tv_sec) +
                           1e-3 * static_cast<double>(cpu_end.tv_nsec - cpu_begin.tv_nsec));
  last_seen_t_s_ = seen->t_s;
  tau_Nm_ = tau;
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
  }
  truth_.f_perp_N = -truth_.X_BasePanel.linear().col(2).dot(truth_.f_Base_onBoard_N);
}

}  // namespace hwall::sim
