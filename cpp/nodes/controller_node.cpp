// hwall_controller_node: the haptic controller (hwall::control::HapticController) on ROS,
// ticked by the robot's joint state stream (1 kHz).
//   ~urdf_path (string, required)     the rig's URDF (description/hwall_rig.urdf)
//   ~map_path (string, required)      the reachability map (.hwmap) for this URDF
//   ~status_rate_hz (double, 100)     /hwall/status at most this often (state time)
//   every field of hwall::control::ControllerConfig under its own name, the observer's under
//   observer/, the static estimator's under static_estimator/, the board motion limits under
//   motion/ (hwall::control::visitFields lists them,
//   launch_ros1/config/controller.yaml explains them; a missing one keeps the header's
//   default, a key under ~ that is no parameter stops the node)
// Subscribes /iiwa/joint_states (sensor_msgs/JointState: position, velocity, effort =
// measured joint torque; mapped by joint names onto the model's joints once, then messages
// with other names are rejected) and runs one controller update per message, publishing
// /iiwa/command/joint_torque (std_msgs/Float64MultiArray, in the joint order of the state
// messages). Subscribes /hwall/target (hwall/HapticTarget, header.frame_id must be the
// model's base frame, iiwa_link_0). Publishes /hwall/status (hwall/HapticStatus). Service
// ~reset_fault (std_srvs/Trigger) leaves a SAFE_STOP once the robot state is good again.
// The first good state starts the controller (the board holds where it is); shutdown stops
// it. Time is the state messages' stamps: run with /use_sim_time against the simulator.
// The node only wires parameters, topics and timing: the control lives in hwall_core.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <geometry_msgs/Pose.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/Trigger.h>

#include "hwall/HapticStatus.h"
#include "hwall/HapticTarget.h"
#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"
#include "pose_msg.hpp"
#include "unknown_params.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::ControllerStatus;
using hwall::control::Fault;
using hwall::control::Mode;

// HapticStatus.mode carries Mode's values: the message's constants and the enum must agree.
constexpr bool sameMode(Mode mode, std::uint8_t message_constant) {
  return static_cast<std::uint8_t>(mode) == message_constant;
}
static_assert(sameMode(Mode::kIdle, hwall::HapticStatus::IDLE), "Mode::kIdle != HapticStatus.IDLE");
static_assert(sameMode(Mode::kApproach, hwall::HapticStatus::APPROACH), "Mode::kApproach != HapticStatus.APPROACH");
static_assert(sameMode(Mode::kHold, hwall::HapticStatus::HOLD), "Mode::kHold != HapticStatus.HOLD");
static_assert(sameMode(Mode::kDoor, hwall::HapticStatus::DOOR), "Mode::kDoor != HapticStatus.DOOR");
static_assert(sameMode(Mode::kUnreachable, hwall::HapticStatus::UNREACHABLE),
              "Mode::kUnreachable != HapticStatus.UNREACHABLE");
static_assert(sameMode(Mode::kSafeStop, hwall::HapticStatus::SAFE_STOP), "Mode::kSafeStop != HapticStatus.SAFE_STOP");
// HapticTarget.kind is cast to TargetKind: likewise.
constexpr bool sameKind(hwall::control::TargetKind kind, std::uint8_t message_constant) {
  return static_cast<std::uint8_t>(kind) == message_constant;
}
static_assert(sameKind(hwall::control::TargetKind::kNone, hwall::HapticTarget::NONE), "TargetKind::kNone != HapticTarget.NONE");
static_assert(sameKind(hwall::control::TargetKind::kStaticWall, hwall::HapticTarget::STATIC_WALL),
              "TargetKind::kStaticWall != HapticTarget.STATIC_WALL");
static_assert(sameKind(hwall::control::TargetKind::kDoor, hwall::HapticTarget::DOOR), "TargetKind::kDoor != HapticTarget.DOOR");


// ROS key of a ControllerConfig field: "observer.gain_per_s" -> "observer/gain_per_s".
std::string paramKey(const char* field_name) {
  std::string key(field_name);
  std::replace(key.begin(), key.end(), '.', '/');
  return key;
}

// Reads each field of ControllerConfig (hwall::control::visitFields) from its parameter; a
// missing one keeps its default. Collects the names of those of the wrong type.
class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& pnh) : pnh_(pnh) {}

  void operator()(const hwall::control::FieldSpec& f, double& value) {
    const std::string name = paramKey(f.name);
    if (pnh_.hasParam(name) && !pnh_.getParam(name, value)) bad("a number", name);
  }
  void operator()(const hwall::control::FieldSpec& f, int& value) {
    const std::string name = paramKey(f.name);
    if (pnh_.hasParam(name) && !pnh_.getParam(name, value)) bad("a whole number", name);
  }
  void operator()(const hwall::control::FieldSpec& f, Eigen::VectorXd& value) {
    const std::string name = paramKey(f.name);
    if (!pnh_.hasParam(name)) return;
    std::vector<double> values;
    if (!pnh_.getParam(name, values)) return bad("a list of numbers", name);
    value = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  }
  void operator()(const hwall::control::FieldSpec& f, Eigen::Vector3d& value) {
    const std::string name = paramKey(f.name);
    if (!pnh_.hasParam(name)) return;
    std::vector<double> values;
    if (!pnh_.getParam(name, values) || values.size() != 3) return bad("a list of 3 numbers", name);
    value = Eigen::Vector3d(values[0], values[1], values[2]);
  }
  void operator()(const hwall::control::FieldSpec& f, hwall::control::BoardPath& value) {
    const std::string name = paramKey(f.name);
    if (!pnh_.hasParam(name)) return;
    std::string text;
    if (!pnh_.getParam(name, text)) return bad("\"cylindrical\" or \"cartesian\"", name);
    try {
      value = hwall::control::boardPathFromString(text);
    } catch (const std::invalid_argument&) {
      bad("\"cylindrical\" or \"cartesian\"", name);
    }
  }
  const std::string& errors() const { return errors_; }

 private:
  void bad(const char* what, const std::string& name) { errors_ += "  ~" + name + " must be " + what + "\n"; }
  const ros::NodeHandle& pnh_;
  std::string errors_;
};

// Parameters under the node's namespace that are neither a field nor the node's own: a typo
// would otherwise keep the default without a word.
std::string unknownParams(const ros::NodeHandle& pnh) {
  std::vector<std::string> known = hwall::control::controllerNodeOwnKeys();
  hwall::control::visitFields(ControllerConfig{}, [&](const hwall::control::FieldSpec& f, const auto&) {
    known.push_back(paramKey(f.name));
  });
  std::string errors;
  for (const std::string& key : hwall::nodes::unknownPrivateParams(pnh, known))
    errors += "  ~" + key + " is not a parameter of this node (a typo? see launch_ros1/config/controller.yaml)\n";
  return errors;
}

ControllerConfig readConfig(const ros::NodeHandle& pnh, std::string& errors) {
  ControllerConfig c;
  ParamReader reader(pnh);
  hwall::control::visitFields(c, reader);
  // The observer runs at the tick rate unless told otherwise.
  if (!pnh.hasParam("observer/sample_frequency_Hz")) c.observer.sample_frequency_Hz = 1.0 / c.tick_s;
  errors = reader.errors() + unknownParams(pnh);
  return c;
}

// At most one message a second per kind, on the wall clock: ROS_*_THROTTLE follows
// ros::Time, i.e. sim time, which may run many times faster than the wall.
class WallThrottle {
 public:
  bool ready() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::seconds(1)) return false;
    last_ = now;
    return true;
  }

 private:
  std::chrono::steady_clock::time_point last_{};
};

class ControllerNode {
 public:
  ControllerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const hwall::model::RobotModel& model,
                 std::shared_ptr<const hwall::map::ReachabilityLookup> map, const ControllerConfig& config,
                 double status_rate_hz)
      : model_(model),
        controller_(model, std::move(map), config),
        status_period_s_(1.0 / status_rate_hz),
        n_(model.numJoints()) {
    state_.q_rad.resize(n_);
    state_.qdot_rad_s.resize(n_);
    state_.tau_measured_Nm.resize(n_);
    // wrong_size_state_ keeps empty vectors: handed to the controller (which then stops
    // safely) when a state message has the right names but not one value per name.
    msg_index_.resize(static_cast<std::size_t>(n_));
    command_msg_.data.resize(static_cast<std::size_t>(n_));
    status_msg_.header.frame_id = model.baseFrame();
    status_msg_.fault.reserve(kFaultCapacity);
    fault_text_.reserve(kFaultCapacity);
    node_fault_.reserve(kFaultCapacity);

    command_pub_ = nh.advertise<std_msgs::Float64MultiArray>("/iiwa/command/joint_torque", 10);
    status_pub_ = nh.advertise<hwall::HapticStatus>("/hwall/status", 100);
    // tcpNoDelay: a 1 kHz loop cannot wait for Nagle's algorithm to fill a packet. (The
    // command's subscriber, the robot driver, sets the same hint on its side.)
    state_sub_ = nh.subscribe("/iiwa/joint_states", 10, &ControllerNode::onJointState, this,
                              ros::TransportHints().tcpNoDelay());
    target_sub_ = nh.subscribe("/hwall/target", 10, &ControllerNode::onTarget, this,
                               ros::TransportHints().tcpNoDelay());
    reset_srv_ = pnh.advertiseService("reset_fault", &ControllerNode::onResetFault, this);
  }

  void stop() {
    if (started_) controller_.stop();
    started_ = false;
  }

 private:
  static constexpr std::size_t kFaultCapacity = 512;

  void onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
    if (!namesKnown() && !learnJointNames(*msg)) return;
    if (msg->name != state_names_) {
      if (name_throttle_.ready()) {
        ROS_ERROR("hwall_controller_node: rejected a joint state on /iiwa/joint_states: its joint names differ from "
                  "the first message's (%s); the driver must keep its names and order",
                  joinNames(state_names_).c_str());
      }
      return;
    }
    const std::size_t count = msg->name.size();
    const bool sizes_ok = msg->position.size() == count && msg->velocity.size() == count && msg->effort.size() == count;
    if (sizes_ok) {
      for (int j = 0; j < n_; ++j) {
        const std::size_t i = msg_index_[static_cast<std::size_t>(j)];
        state_.q_rad[j] = msg->position[i];
        state_.qdot_rad_s[j] = msg->velocity[i];
        state_.tau_measured_Nm[j] = msg->effort[i];
      }
    }
    state_.t_s = msg->header.stamp.toSec();
    wrong_size_state_.t_s = state_.t_s;

    if (!started_) {
      // The torque stream starts only from a good state: the board then holds where it is.
      if (!sizes_ok) return;
      try {
        controller_.start(state_);
      } catch (const std::invalid_argument& error) {
        if (start_throttle_.ready()) ROS_ERROR("hwall_controller_node: waiting for a good robot state: %s", error.what());
        return;
      }
      started_ = true;
      next_status_s_ = state_.t_s;
      ROS_INFO("hwall_controller_node: started at t = %.3f s; the board holds where it is", state_.t_s);
      publishStatus(controller_.status());
      return;  // start() took this state: the first update is the next one's
    }

    const Eigen::VectorXd& tau_Nm = controller_.update(sizes_ok ? state_ : wrong_size_state_);
    for (int j = 0; j < n_; ++j) command_msg_.data[msg_index_[static_cast<std::size_t>(j)]] = tau_Nm[j];
    command_pub_.publish(command_msg_);

    const ControllerStatus& status = controller_.status();
    logTransitions(status);
    if (state_.t_s >= next_status_s_) {
      next_status_s_ = std::max(next_status_s_ + status_period_s_, state_.t_s);
      publishStatus(status);
    }
  }

  bool namesKnown() const { return !state_names_.empty(); }

  // Maps the model's joints onto the first state message's names (once).
  bool learnJointNames(const sensor_msgs::JointState& msg) {
    const std::vector<std::string>& model_names = model_.jointNames();
    bool ok = msg.name.size() == model_names.size();
    for (int j = 0; ok && j < n_; ++j) {
      const auto it = std::find(msg.name.begin(), msg.name.end(), model_names[static_cast<std::size_t>(j)]);
      ok = it != msg.name.end();
      if (ok) msg_index_[static_cast<std::size_t>(j)] = static_cast<std::size_t>(it - msg.name.begin());
    }
    if (!ok) {
      if (name_throttle_.ready()) {
        ROS_ERROR("hwall_controller_node: rejected a joint state on /iiwa/joint_states: names (%s) are not the "
                  "model's joints (%s); remap the driver's joint names",
                  joinNames(msg.name).c_str(), joinNames(model_names).c_str());
      }
      return false;
    }
    state_names_ = msg.name;
    return true;
  }

  static std::string joinNames(const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
    return out.empty() ? "none" : out;
  }

  void onTarget(const hwall::HapticTarget::ConstPtr& msg) {
    if (msg->header.frame_id != model_.baseFrame()) {
      // Not handed to the controller: it keeps the last accepted target (and its watchdog
      // holds the board if no good target follows).
      node_fault_ = "target rejected: header.frame_id '" + msg->header.frame_id + "' is not the robot base '" +
                    model_.baseFrame() + "' (send targets in " + model_.baseFrame() + ")";
      if (frame_throttle_.ready()) ROS_ERROR("hwall_controller_node: %s", node_fault_.c_str());
      return;
    }
    node_fault_.clear();
    if (!started_) return;  // the source repeats its target at 100 Hz: the next one counts
    hwall::control::HapticTarget target;
    // An unknown kind stays unknown: the controller rejects it and says so.
    target.kind = static_cast<hwall::control::TargetKind>(msg->kind);
    target.target_id = msg->target_id;
    target.wall_yaw_rad = msg->wall_yaw_rad;
    target.sample_index = msg->sample_index;
    target.p_BaseContact_m = Eigen::Vector3d(msg->contact_point_m.x, msg->contact_point_m.y, msg->contact_point_m.z);
    target.p_BaseHinge_m = Eigen::Vector3d(msg->hinge_point_m.x, msg->hinge_point_m.y, msg->hinge_point_m.z);
    target.door_width_m = msg->door_width_m;
    target.door_stiffness_N_per_m = msg->door_stiffness_n_per_m;
    target.door_damping_Ns_per_m = msg->door_damping_n_s_per_m;
    controller_.setTarget(target, state_.t_s);
  }

  bool onResetFault(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
    const ControllerStatus& status = controller_.status();
    if (!started_) {
      response.success = false;
      response.message = "not started: no good robot state yet";
    } else if (status.mode != Mode::kSafeStop) {
      response.success = false;
      response.message = std::string("not in SAFE_STOP (mode ") + hwall::control::toString(status.mode) + ")";
    } else if (controller_.resetFault()) {
      response.success = true;
      response.message = "left SAFE_STOP: the board holds where it is";
      ROS_WARN("hwall_controller_node: SAFE_STOP reset by ~reset_fault");
    } else {
      response.success = false;
      response.message = std::string("still unsafe: ") + hwall::control::toString(status.fault);
    }
    return true;
  }

  // Logs each change of mode, and of fault at most once a second: nothing else is logged
  // from the 1 kHz path.
  void logTransitions(const ControllerStatus& status) {
    if (status.mode != logged_mode_) {
      const Mode from = logged_mode_;
      logged_mode_ = status.mode;
      if (status.mode == Mode::kSafeStop) {
        ROS_ERROR("hwall_controller_node: mode %s -> SAFE_STOP: %s (call ~reset_fault once it is cleared)",
                  hwall::control::toString(from), hwall::control::toString(status.fault));
      } else {
        ROS_INFO("hwall_controller_node: mode %s -> %s (target %u, reachable %s)", hwall::control::toString(from),
                 hwall::control::toString(status.mode), status.target_id, status.reachable ? "yes" : "no");
      }
    }
    if (status.fault != logged_fault_ && fault_throttle_.ready()) {
      logged_fault_ = status.fault;
      if (status.fault == Fault::kNone) {
        ROS_INFO("hwall_controller_node: fault cleared");
      } else if (status.fault == Fault::kTorqueClamped) {
        ROS_WARN("hwall_controller_node: %s", hwall::control::toString(status.fault));
      } else {
        ROS_ERROR("hwall_controller_node: %s", hwall::control::toString(status.fault));
      }
    }
  }

  void publishStatus(const ControllerStatus& status) {
    hwall::HapticStatus& m = status_msg_;
    m.header.stamp = ros::Time(state_.t_s);
    m.mode = static_cast<std::uint8_t>(status.mode);
    m.target_id = status.target_id;
    m.reachable = status.reachable;
    m.sample_index = status.sample_index;
    m.redirection_rad = status.redirection_rad;
    // The estimate is in base axes about the panel origin; the message wants panel axes.
    const Eigen::Matrix3d R_PanelBase = status.X_BasePanel.linear().transpose();
    const Eigen::Vector3d f_Panel_N = R_PanelBase * status.wrench.F_Base.head<3>();
    const Eigen::Vector3d tau_Panel_Nm = R_PanelBase * status.wrench.F_Base.tail<3>();
    m.wrench_panel.force.x = f_Panel_N.x();
    m.wrench_panel.force.y = f_Panel_N.y();
    m.wrench_panel.force.z = f_Panel_N.z();
    m.wrench_panel.torque.x = tau_Panel_Nm.x();
    m.wrench_panel.torque.y = tau_Panel_Nm.y();
    m.wrench_panel.torque.z = tau_Panel_Nm.z();
    m.normal_force_n = status.wrench.normal_force_N;
    m.normal_force_static_n = status.wrench_static.normal_force_N;
    m.door_angle_rad = status.door_angle_rad;
    m.door_displacement_m = status.door_displacement_m;
    m.in_contact = status.in_contact;
    m.board_arrived = status.board_arrived;
    hwall::nodes::toPoseMsg(status.X_BasePanel, m.panel_pose);
    hwall::nodes::toPoseMsg(status.X_BasePanelRef, m.panel_reference);
    m.panel_speed_mps = status.V_BasePanel.head<3>().norm();
    m.contact_time = status.contact_time_s;
    // The controller's fault, then the node's own (a target it did not pass on).
    fault_text_.assign(hwall::control::toString(status.fault));
    if (!node_fault_.empty()) fault_text_.append(fault_text_.empty() ? "" : "; ").append(node_fault_);
    m.fault.assign(fault_text_);
    status_pub_.publish(m);
  }

  const hwall::model::RobotModel& model_;
  hwall::control::HapticController controller_;
  double status_period_s_;
  int n_;
  bool started_ = false;
  double next_status_s_ = 0.0;
  std::vector<std::string> state_names_;   // of the first good state message
  std::vector<std::size_t> msg_index_;     // model joint j is message entry msg_index_[j]
  hwall::control::RobotState state_;
  hwall::control::RobotState wrong_size_state_;
  std_msgs::Float64MultiArray command_msg_;
  hwall::HapticStatus status_msg_;
  std::string fault_text_;
  std::string node_fault_;
  Mode logged_mode_ = Mode::kIdle;
  Fault logged_fault_ = Fault::kNone;
  WallThrottle name_throttle_, start_throttle_, frame_throttle_, fault_throttle_;
  ros::Publisher command_pub_, status_pub_;
  ros::Subscriber state_sub_, target_sub_;
  ros::ServiceServer reset_srv_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "hwall_controller_node");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::string urdf_path, map_path;
  if (!pnh.getParam("urdf_path", urdf_path) || urdf_path.empty()) {
    ROS_FATAL("hwall_controller_node: parameter ~urdf_path is not set; give the rig's URDF "
              "(e.g. _urdf_path:=$(rospack find hwall)/description/hwall_rig.urdf)");
    return EXIT_FAILURE;
  }
  if (!pnh.getParam("map_path", map_path) || map_path.empty()) {
    ROS_FATAL("hwall_controller_node: parameter ~map_path is not set; give the reachability map built for this "
              "URDF (e.g. _map_path:=$(rospack find hwall)/maps/iiwa7_board_roll_fixed.hwmap)");
    return EXIT_FAILURE;
  }
  const double status_rate_hz = pnh.param("status_rate_hz", 100.0);
  if (!(std::isfinite(status_rate_hz) && status_rate_hz > 0.0)) {
    ROS_FATAL("hwall_controller_node: ~status_rate_hz must be > 0 (100 suits the VR side), got %g", status_rate_hz);
    return EXIT_FAILURE;
  }
  std::string param_errors;
  const ControllerConfig config = readConfig(pnh, param_errors);
  if (!param_errors.empty()) {
    ROS_FATAL("hwall_controller_node: bad parameters (see launch_ros1/config/controller.yaml):\n%s",
              param_errors.c_str());
    return EXIT_FAILURE;
  }

  std::unique_ptr<hwall::model::RobotModel> model;
  std::unique_ptr<ControllerNode> node;
  try {
    model = std::make_unique<hwall::model::RobotModel>(hwall::model::RobotModel::fromUrdfFile(urdf_path));
    const std::string problems = hwall::control::validateControllerConfig(config, model->numJoints());
    if (!problems.empty()) {
      ROS_FATAL("hwall_controller_node: bad controller parameters (see launch_ros1/config/controller.yaml):\n%s",
                problems.c_str());
      return EXIT_FAILURE;
    }
    auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(map_path));
    node = std::make_unique<ControllerNode>(nh, pnh, *model, std::move(map), config, status_rate_hz);
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_controller_node: %s", error.what());
    return EXIT_FAILURE;
  }
  ROS_INFO("hwall_controller_node: %s, map %s, %d joints; waiting for /iiwa/joint_states", urdf_path.c_str(),
           map_path.c_str(), model->numJoints());
  ros::spin();
  node->stop();
  return EXIT_SUCCESS;
}
