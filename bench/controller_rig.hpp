// The closed loop that the controller benchmarks run in one process, without ROS: the DART
// rig (bench_rig.hpp's configuration: friction, damping, torque-sensor noise), a simulated
// user, the haptic controller on the rig's URDF model and the shipped map, and a stand-in for
// the VR side that repeats the current target at 100 Hz.
//
// One tick is one cycle of the real robot's 1 kHz loop:
//   user.preStep(t); rig.setJointTorqueCommand(tau); rig.step(); user.postStep(world);
//   state -> controller.update() -> tau
// so the torque computed from the state after step k acts during step k + 1 (one tick of
// command delay, like the robot's). Only controller.update() is timed: its wall time
// (steady_clock, what a real-time loop cares about, preemption by other processes included)
// and the thread's CPU time (CLOCK_THREAD_CPUTIME_ID, which a busy machine does not inflate);
// the physics and the truth read-out are not.
//
//   ControllerRig loop(ControllerRigConfig{}, scenario);
//   loop.setTarget(target);          // repeated every target_period_s from now on
//   while (!loop.finished()) { loop.tick(); read loop.truth(), loop.controller().status(); }
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <time.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_rig.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_dynamics.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace hwall::bench {

inline std::string defaultMapPath() { return std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap"; }

struct ControllerRigConfig {
  hwall::sim::RigWorldConfig rig = benchmarkRigConfig();
  hwall::control::ControllerConfig controller;  // the shipped defaults unless a bench says otherwise
  std::string map_path = defaultMapPath();
  double target_period_s = 0.01;                // the VR side's 100 Hz
  std::size_t expected_ticks = 200000;          // reserve for the update() timings
};

// Ground truth after a tick, in the robot base frame (iiwa_link_0).
struct LoopTruth {
  double t_s = 0.0;
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();  // DART's panel frame
  Eigen::Vector3d v_BasePanel_mps = Eigen::Vector3d::Zero();      // its linear velocity
  Eigen::Vector3d f_Base_onBoard_N = Eigen::Vector3d::Zero();     // the palm's force on the board
  double f_perp_N = 0.0;      // -n . f with n the true board normal: positive into the board
  bool palm_on_board = false; // any palm-board contact in the last step
};

class ControllerRig {
 public:
  // Loads the URDF, the map and the scenario's user, starts the controller at the rig's
  // initial state. Throws what the parts throw (bad config, missing files).
  ControllerRig(const ControllerRigConfig& config, hwall::sim::Scenario scenario)
      : config_(config),
        rig_(config.rig),
        user_(std::move(scenario)),
        model_(hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path)),
        map_(std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path))),
        controller_(model_, map_, config.controller) {
    if (!(config.target_period_s > 0.0)) {
      throw std::invalid_argument("ControllerRig: target_period_s must be > 0 (e.g. 0.01 for 100 Hz)");
    }
    user_.addTo(*rig_.world());
    base_body_ = rig_.skeleton()->getBodyNode(model_.baseFrame());
    panel_body_ = rig_.skeleton()->getBodyNode(model_.tipFrame());
    if (base_body_ == nullptr || panel_body_ == nullptr) {
      throw std::runtime_error("ControllerRig: the rig's skeleton lacks '" + model_.baseFrame() + "' or '" +
                               model_.tipFrame() + "'");
    }
    state_.q_rad = rig_.state().q_rad;
    state_.qdot_rad_s = rig_.state().qdot_rad_s;
    state_.tau_measured_Nm = rig_.state().tau_measured_Nm;
    state_.t_s = rig_.state().time_s;
    controller_.start(state_);
    // Until the first update the drives hold the arm with the model's gravity torques, as a
    // driver does before the controller's torque stream starts.
    hwall::model::DynamicsData dyn(model_, config.controller.observer.g_Base_m_s2);
    tau_Nm_ = hwall::model::gravityTorques(model_, dyn, state_.q_rad);
    update_us_.reserve(config.expected_ticks);
    update_cpu_us_.reserve(config.expected_ticks);
    readTruth();
  }

  // The target the VR side sends from now on: at the next tick and then every target_period_s.
  void setTarget(const hwall::control::HapticTarget& target) {
    target_ = target;
    next_target_s_ = rig_.time_s();
  }
  // An extra force on a rig body for the next tick only (world frame, at p_Body_m in the body).
  void applyExternalForce(const std::string& body, const Eigen::Vector3d& f_World_N,
                          const Eigen::Vector3d& p_Body_m = Eigen::Vector3d::Zero()) {
    rig_.applyExternalForce(body, f_World_N, p_Body_m);
  }

  void tick() {
    user_.preStep(rig_.time_s());
    rig_.setJointTorqueCommand(tau_Nm_);
    const hwall::sim::RigState& s = rig_.step();
    user_.postStep(*rig_.world());
    state_.t_s = s.time_s;
    state_.q_rad = s.q_rad;
    state_.qdot_rad_s = s.qdot_rad_s;
    state_.tau_measured_Nm = s.tau_measured_Nm;
    // A target message arrives between two robot states (ROS callbacks run before the tick).
    target_sent_ = state_.t_s >= next_target_s_ - 1e-9;
    if (target_sent_) {
      controller_.setTarget(target_, state_.t_s);
      next_target_s_ += config_.target_period_s;
    }
    timespec cpu_begin{}, cpu_end{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_begin);
    const auto begin = std::chrono::steady_clock::now();
    const Eigen::VectorXd& tau = controller_.update(state_);
    const auto end = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_end);
    update_us_.push_back(std::chrono::duration<double, std::micro>(end - begin).count());
    update_cpu_us_.push_back(1e6 * static_cast<double>(cpu_end.tv_sec - cpu_begin.tv_sec) +
                             1e-3 * static_cast<double>(cpu_end.tv_nsec - cpu_begin.tv_nsec));
    tau_Nm_ = tau;
    readTruth();
  }

  // The operator's reset of a SAFE_STOP (HapticController::resetFault).
  bool resetFault() { return controller_.resetFault(); }
  // The operator moves the arm (brakes released, by hand) to q at rest, e.g. back inside its
  // joint limits; the controller sees it in the next state.
  void moveArm(const Eigen::VectorXd& q_rad) { rig_.reset(q_rad); }

  bool finished() const { return user_.finished(rig_.time_s()); }
  // Whether the last tick passed the target to the controller (before its update), and which.
  bool targetSent() const { return target_sent_; }
  const hwall::control::HapticTarget& target() const { return target_; }
  // The last torque command (the output of the last update; before any: gravity torques).
  const Eigen::VectorXd& torqueCommand_Nm() const { return tau_Nm_; }
  double time_s() const { return rig_.time_s(); }
  const LoopTruth& truth() const { return truth_; }
  const hwall::control::RobotState& state() const { return state_; }
  const hwall::control::HapticController& controller() const { return controller_; }
  const hwall::control::ControllerStatus& status() const { return controller_.status(); }
  const hwall::sim::SimulatedUser& user() const { return user_; }
  const hwall::sim::RigWorld& rig() const { return rig_; }
  const hwall::map::ReachabilityLookup& map() const { return *map_; }
  const hwall::model::RobotModel& model() const { return model_; }
  // Wall time of every controller.update() so far, microseconds.
  const std::vector<double>& updateDurations_us() const { return update_us_; }
  // CPU time of the same calls, microseconds.
  const std::vector<double>& updateCpuTimes_us() const { return update_cpu_us_; }
  // Where a base-frame point is in the world (the user's scripts are in the world frame).
  Eigen::Vector3d worldFromBase(const Eigen::Vector3d& p_Base_m) const {
    return base_body_->getWorldTransform() * p_Base_m;
  }

 private:
  void readTruth() {
    const Eigen::Isometry3d X_BaseWorld = base_body_->getWorldTransform().inverse();
    const hwall::sim::UserTruth& u = user_.truth();
    truth_.t_s = rig_.time_s();
    truth_.X_BasePanel = X_BaseWorld * panel_body_->getWorldTransform();
    truth_.v_BasePanel_mps = X_BaseWorld.linear() * panel_body_->getLinearVelocity();
    truth_.f_Base_onBoard_N = X_BaseWorld.linear() * u.f_World_onBoard;
    truth_.f_perp_N = -truth_.X_BasePanel.linear().col(2).dot(truth_.f_Base_onBoard_N);
    truth_.palm_on_board = u.in_contact;
  }

  ControllerRigConfig config_;
  hwall::sim::RigWorld rig_;
  hwall::sim::SimulatedUser user_;
  hwall::model::RobotModel model_;
  std::shared_ptr<const hwall::map::ReachabilityLookup> map_;
  hwall::control::HapticController controller_;
  dart::dynamics::BodyNode* base_body_ = nullptr;
  dart::dynamics::BodyNode* panel_body_ = nullptr;
  hwall::control::RobotState state_;
  hwall::control::HapticTarget target_;  // kind NONE until a bench sets one
  double next_target_s_ = 0.0;
  bool target_sent_ = false;
  Eigen::VectorXd tau_Nm_;
  std::vector<double> update_us_;
  std::vector<double> update_cpu_us_;
  LoopTruth truth_;
};

}  // namespace hwall::bench
