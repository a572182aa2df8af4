// hwall_controller_node: the haptic controller (hwall::control::HapticController) on ROS,
// ticked by the robot's joint state stream (1 kHz). docs/nodes.md describes it in full.
// Parameters (each range enforced at start, with a message naming the parameter):
//   ~urdf_path (string, required)     the rig's URDF (description/hwall_rig.urdf)
//   ~map_path (string, required)      the reachability map (.hwmap) built from that URDF: its
//                                     robot.urdf_sha256 must be the URDF's SHA-256, or the
//                                     node refuses to start (hwall/map/map_identity.hpp)
//   ~map_collision_margin_m (double, 0.01), ~map_keep_out_file (string, "")  the collision
//                                     settings the map must have been built with (its
//                                     build.collision), or the node refuses to start
//   ~status_rate_hz (double, 100; 1 .. 1000)  /hwall/status at most this often (state time),
//                                     plus one on each change of mode
//   ~state_timeout_s (double, 0.05; 0.005 .. 1.0)  the state watchdog: no joint state for
//                                     longer (wall clock; sim time under /use_sim_time) and
//                                     /hwall/status says "robot state stream lost for ... s"
//   every field of hwall::control::ControllerConfig under its own name, the observer's under
//   observer/, the static estimator's under static_estimator/, the board motion limits under
//   motion/ (hwall::control::visitFields lists them with their ranges,
//   launch_ros1/config/controller.yaml explains them; a missing one keeps the header's
//   default, a key under ~ that is no parameter stops the node)
// Subscribes /iiwa/joint_states (sensor_msgs/JointState: position, velocity, effort =
// measured joint torque; mapped by joint names onto the model's joints once, then messages
// with other names are rejected) and runs one controller update per message, publishing
// /iiwa/command/joint_torque (std_msgs/Float64MultiArray, in the joint order of the state
// messages). Subscribes /hwall/target (hwall/HapticTarget) and /hwall/user (hwall/UserState),
// both with header.frame_id the model's base frame (iiwa_link_0) or rejected. Publishes
// /hwall/status (hwall/HapticStatus). Service ~reset_fault (std_srvs/Trigger) leaves a
// SAFE_STOP once the robot state is good again.
//
// Threads (the 1 kHz path does nothing but the control):
//   control    its own callback queue: /iiwa/joint_states -> take the hand-overs, update(),
//              publish the torque command (preallocated), hand a status snapshot on
//              (control_loop.hpp: lock-free, allocation-free);
//   target     its own callback queue: /hwall/target -> prepareTarget (map lookups, door
//              geometry) -> the newest-wins hand-over;
//   service    the global queue: /hwall/user -> the hand hand-over; ~reset_fault -> a request
//              the control thread answers at its next tick;
//   status     builds and publishes /hwall/status from the snapshots, logs every change of
//              mode and fault, runs the state watchdog, logs dropped targets (throttled).
// The first good state starts the controller (the board holds where it is); shutdown stops
// it. Time is the state messages' stamps: run with /use_sim_time against the simulator.
// The node only wires parameters, topics and timing: the control lives in hwall_core.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/Trigger.h>

#include "control_loop.hpp"
#include "hwall/HapticStatus.h"
#include "hwall/HapticTarget.h"
#include "hwall/UserState.h"
#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_identity.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"
#include "map_collision_params.hpp"
#include "node_params.hpp"
#include "pose_msg.hpp"
#include "realtime.hpp"
#include "unknown_params.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::ControllerStatus;
using hwall::control::Fault;
using hwall::control::Mode;
using Controller = hwall::control::HapticController;
using PreparedTarget = hwall::control::PreparedTarget;
using Loop = hwall::nodes::ControlLoop<Controller, PreparedTarget>;
using hwall::nodes::RangeCheck;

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

// The node's own parameters beside ControllerConfig's fields, with their ranges.
// status_rate_hz: 100 Hz is what the VR side reads; above the 1 kHz state rate a status per
// state is all there can be. state_timeout_s: 5 ms is 5 state periods (FRI's delay and jitter
// are 1 to 2 ms: issue 11); 50 ms, 50 lost states, is far beyond any jitter and well inside
// the 0.1 to 3 s outages the VR side must hear of; above 1 s the VR side would hear too late.
constexpr RangeCheck kStatusRate{"status_rate_hz", 1.0, 1000.0, "Hz", "100 suits the VR side"};
constexpr RangeCheck kStateTimeout{"state_timeout_s", 0.005, 1.0, "s",
                                   "0.05 = 50 lost states at 1 kHz"};
const std::vector<std::string>& nodeOwnKeys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k = hwall::control::controllerNodeOwnKeys();
    for (const char* own : {"state_timeout_s", hwall::nodes::kMapCollisionMarginParam, hwall::nodes::kMapKeepOutFileParam,
                            "realtime/priority", "realtime/lock_memory", "realtime/required"})
      if (std::find(k.begin(), k.end(), own) == k.end()) k.push_back(own);
    return k;
  }();
  return keys;
}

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
    if (!pnh_.hasParam(name) || pnh_.getParam(name, value)) return;
    // A switch (range 0 .. 1: dry_run, robot_compensates_gravity, ...) takes true/false too.
    bool flag = false;
    const bool is_switch = f.range.min == 0.0 && f.range.max == 1.0;
    if (is_switch && pnh_.getParam(name, flag)) value = flag ? 1 : 0;
    else bad(is_switch ? "0, 1, true or false" : "a whole number", name);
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
  std::vector<std::string> known = nodeOwnKeys();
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
// ros::Time, i.e. sim time, which may run many times faster than the wall. One thread each.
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

std::int64_t steadyNow_ns() {
  // steady_clock::now() is clock_gettime(CLOCK_MONOTONIC): a vDSO read, no system call, no
  // allocation; the same clock as ControlLoop::waitForStatus.
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
  return out.empty() ? "none" : out;
}

struct NodeParams {
  double status_rate_hz = 100.0;
  double state_timeout_s = 0.05;
  hwall::nodes::RealtimeRequest realtime{80, true};
  bool realtime_required = false;  // a refusal of what realtime asks for stops the node
};

// A fault the node found in an input it did not pass on (a target or user state in the
// wrong frame): written by the thread of that input, read by the status thread.
class NodeFault {
 public:
  void set(std::string text) {
    std::lock_guard<std::mutex> lock(mutex_);
    text_ = std::move(text);
  }
  void clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    text_.clear();
  }
  void appendTo(std::string& out) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!text_.empty()) out.append(out.empty() ? "" : "; ").append(text_);
  }

 private:
  mutable std::mutex mutex_;
  std::string text_;
};

class ControllerNode {
 public:
  ControllerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const hwall::model::RobotModel& model,
                 std::shared_ptr<const hwall::map::ReachabilityLookup> map, const ControllerConfig& config,
                 const NodeParams& params, const hwall::nodes::RealtimeOutcome& memory)
      : model_(model),
        controller_(model, std::move(map), config),
        loop_(controller_, 1.0 / params.status_rate_hz),
        params_(params),
        realtime_(memory),
        n_(model.numJoints()) {
    // Everything the control thread touches per tick is sized here, once.
    state_.q_rad.resize(n_);
    state_.qdot_rad_s.resize(n_);
    state_.tau_measured_Nm.resize(n_);
    // wrong_size_state_ keeps empty vectors: handed to the controller (which then stops
    // safely) when a state message has the right names but not one value per name.
    msg_index_.resize(static_cast<std::size_t>(n_));
    command_msg_.data.resize(static_cast<std::size_t>(n_));
    status_msg_.header.frame_id = model.baseFrame();
    status_msg_.hand_separation_m = -1.0;  // unknown until the controller reports it

    command_pub_ = nh.advertise<std_msgs::Float64MultiArray>("/iiwa/command/joint_torque", 10);
    status_pub_ = nh.advertise<hwall::HapticStatus>("/hwall/status", 100);

    // The control thread's queue: the joint states only. tcpNoDelay: a 1 kHz loop cannot
    // wait for Nagle's algorithm to fill a packet (the robot driver sets the same hint).
    ros::NodeHandle control_nh(nh);
    control_nh.setCallbackQueue(&control_queue_);
    state_sub_ = control_nh.subscribe("/iiwa/joint_states", 10, &ControllerNode::onJointState, this,
                                      ros::TransportHints().tcpNoDelay());
    // The target thread's queue. 10 waiting messages at most (roscpp drops the oldest beyond);
    // the hand-over to the control thread keeps only the newest.
    ros::NodeHandle target_nh(nh);
    target_nh.setCallbackQueue(&target_queue_);
    target_sub_ = target_nh.subscribe("/hwall/target", 10, &ControllerNode::onTarget, this,
                                      ros::TransportHints().tcpNoDelay());
    // The global queue (service thread): the user's hand and the reset service.
    user_sub_ = nh.subscribe("/hwall/user", 10, &ControllerNode::onUser, this, ros::TransportHints().tcpNoDelay());
    reset_srv_ = pnh.advertiseService("reset_fault", &ControllerNode::onResetFault, this);
  }

  // False if the control thread could not start as ~realtime/required demands.
  bool run() {
    status_thread_ = std::thread([this] { statusThread(); });
    control_thread_ = std::thread([this] { controlThread(); });
    target_spinner_.start();
    service_spinner_.start();
    ros::waitForShutdown();
    stop_control_.store(true);
    control_thread_.join();
    target_spinner_.stop();
    service_spinner_.stop();
    stop_status_.store(true);
    status_thread_.join();
    if (loop_.started()) controller_.stop();
    return !control_failed_.load();
  }

 private:
  // --- control thread ---------------------------------------------------------------
  // Our own thread (not a roscpp spinner) so that it is made real-time before its first
  // state: SCHED_FIFO at ~realtime/priority and its stack pre-faulted (realtime.hpp).
  void controlThread() {
    hwall::nodes::RealtimeOutcome outcome = realtime_;
    hwall::nodes::makeThisThreadRealtime(params_.realtime, hwall::nodes::readRealtimePermissions(),
                                         hwall::nodes::RealtimeCalls{}, outcome);
    if (!outcome.warnings.empty()) {
      ROS_WARN("hwall_controller_node: %s", outcome.warnings.c_str());
      if (params_.realtime_required) {
        ROS_FATAL("hwall_controller_node: ~realtime/required is true and real-time scheduling was refused (above)");
        control_failed_.store(true);
        ros::shutdown();
        return;
      }
    }
    ROS_INFO("hwall_controller_node: %s", outcome.summary.c_str());
    while (!stop_control_.load(std::memory_order_relaxed) && ros::ok())
      control_queue_.callAvailable(ros::WallDuration(0.1));
  }

  // Per message: no allocation in our code (the vectors are sized, the hand-overs are fixed
  // buffers, the command message is preallocated and filled in place), no lock, no log.
  // roscpp itself deserializes the message before this call and serializes the command in
  // publish(): those allocations are the ROS transport's, outside the control step
  // (tests/cpp/test_control_loop.cpp counts the step's).
  void onJointState(const sensor_msgs::JointState::ConstPtr& msg) {
    const std::int64_t arrived_ns = steadyNow_ns();
    if (!names_known_.load(std::memory_order_relaxed) && !learnJointNames(*msg)) return;
    if (msg->name != state_names_) {  // element-wise compare: no allocation
      names_rejected_.fetch_add(1, std::memory_order_relaxed);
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

    if (!loop_.started()) {
      // Before the torque stream: start() may allocate and its error is kept for the status
      // thread to log (this thread does not log).
      if (!sizes_ok) return;
      try {
        loop_.start(state_, arrived_ns);
      } catch (const std::invalid_argument& error) {
        std::lock_guard<std::mutex> lock(start_error_mutex_);
        start_error_ = error.what();
      }
      return;  // start() took this state: the first update is the next one's
    }

    const Eigen::VectorXd& tau_Nm = loop_.step(sizes_ok ? state_ : wrong_size_state_, arrived_ns);
    for (int j = 0; j < n_; ++j) command_msg_.data[msg_index_[static_cast<std::size_t>(j)]] = tau_Nm[j];
    command_pub_.publish(command_msg_);
    loop_.noteWork(static_cast<double>(steadyNow_ns() - arrived_ns) * 1e-9);
  }

  // Maps the model's joints onto the first state message's names (once, before the torque
  // stream: the copy of the names allocates then and never again).
  bool learnJointNames(const sensor_msgs::JointState& msg) {
    const std::vector<std::string>& model_names = model_.jointNames();
    bool ok = msg.name.size() == model_names.size();
    for (int j = 0; ok && j < n_; ++j) {
      const auto it = std::find(msg.name.begin(), msg.name.end(), model_names[static_cast<std::size_t>(j)]);
      ok = it != msg.name.end();
      if (ok) msg_index_[static_cast<std::size_t>(j)] = static_cast<std::size_t>(it - msg.name.begin());
    }
    if (!ok) {
      std::lock_guard<std::mutex> lock(start_error_mutex_);
      start_error_ = "rejected a joint state on /iiwa/joint_states: names (" + joinNames(msg.name) +
                     ") are not the model's joints (" + joinNames(model_names) + "); remap the driver's joint names";
      return false;
    }
    state_names_ = msg.name;
    names_known_.store(true, std::memory_order_release);
    return true;
  }

  // --- target thread ----------------------------------------------------------------
  void onTarget(const hwall::HapticTarget::ConstPtr& msg) {
    if (msg->header.frame_id != model_.baseFrame()) {
      // Not handed to the controller: it keeps the last accepted target (and its watchdog
      // holds the board if no good target follows).
      const std::string why = "target rejected: header.frame_id '" + msg->header.frame_id +
                              "' is not the robot base '" + model_.baseFrame() + "' (send targets in " +
                              model_.baseFrame() + ")";
      if (target_frame_throttle_.ready()) ROS_ERROR("hwall_controller_node: %s", why.c_str());
      target_fault_.set(why);
      return;
    }
    target_fault_.clear();
    if (!loop_.started()) return;  // the source repeats its target at 100 Hz: the next one counts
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
    // Map lookups and door geometry here, on this thread; the control thread applies it.
    loop_.postTarget(controller_.prepareTarget(target));
  }

  // --- service thread ---------------------------------------------------------------
  void onUser(const hwall::UserState::ConstPtr& msg) {
    if (msg->header.frame_id != model_.baseFrame()) {
      const std::string why = "user state rejected: header.frame_id '" + msg->header.frame_id +
                              "' is not the robot base '" + model_.baseFrame() +
                              "' (the tracker must publish /hwall/user in " + model_.baseFrame() + ")";
      if (user_frame_throttle_.ready()) ROS_ERROR("hwall_controller_node: %s", why.c_str());
      user_fault_.set(why);
      return;
    }
    hwall::control::UserHand hand;
    hand.t_s = msg->header.stamp.toSec();
    // confidence 0 (or NaN) means "not tracked: ignore the positions" (UserState.msg).
    hand.tracked = msg->confidence > 0.0f;
    hand.p_BaseHand_m = Eigen::Vector3d(msg->palm_m.x, msg->palm_m.y, msg->palm_m.z);
    hand.v_BaseHand_mps = Eigen::Vector3d(msg->palm_velocity_mps.x, msg->palm_velocity_mps.y, msg->palm_velocity_mps.z);
    if (hand.tracked && !(hand.p_BaseHand_m.allFinite() && hand.v_BaseHand_mps.allFinite() && std::isfinite(hand.t_s))) {
      const std::string why = "user state rejected: a tracked palm with a NaN or infinite position or velocity";
      if (user_frame_throttle_.ready()) ROS_ERROR("hwall_controller_node: %s", why.c_str());
      user_fault_.set(why);
      return;
    }
    user_fault_.clear();
    loop_.postUserHand(hand);
  }

  bool onResetFault(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
    response.success = false;
    if (!loop_.started()) {
      response.message = "not started: no good robot state yet";
      return true;
    }
    // The control thread answers at its next state. 1 s of wall time covers any scheduling
    // delay of a live stream; past it the stream is gone and the watchdog already says so.
    const std::uint64_t request = loop_.requestReset();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    hwall::nodes::ResetReply reply;
    while (!loop_.resetReply(request, reply)) {
      if (std::chrono::steady_clock::now() > deadline || !ros::ok()) {
        response.message = "no robot state within 1 s: the controller answers a reset at its next joint state";
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    switch (reply.outcome) {
      case hwall::nodes::ResetOutcome::kReset:
        response.success = true;
        response.message = "left SAFE_STOP: the board holds where it is";
        ROS_WARN("hwall_controller_node: SAFE_STOP reset by ~reset_fault");
        break;
      case hwall::nodes::ResetOutcome::kNotInSafeStop:
        response.message = std::string("not in SAFE_STOP (mode ") + hwall::control::toString(reply.mode) + ")";
        break;
      case hwall::nodes::ResetOutcome::kStillUnsafe:
        response.message = std::string("still unsafe: ") + hwall::control::toString(reply.fault);
        break;
    }
    return true;
  }

  // --- status thread ----------------------------------------------------------------
  void statusThread() {
    const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / params_.status_rate_hz);
    // Wake at least every 10 ms (or each status period if shorter) for the watchdog.
    const std::int64_t wake_ns = std::min<std::int64_t>(period_ns, 10000000);
    std::int64_t next_lost_status_ns = 0;
    hwall::nodes::StatusSnapshot snapshot;
    while (!stop_status_.load()) {
      loop_.waitForStatus(wake_ns);
      logStartProblems();
      bool published = false;
      while (loop_.popStatus(snapshot)) {
        if (snapshot.first)
          ROS_INFO("hwall_controller_node: started at t = %.3f s; the board holds where it is", snapshot.t_s);
        logTransitions(snapshot.status);
        publishStatus(snapshot, ros::Time(snapshot.t_s), 0.0);
        published = true;
      }
      logDrops(snapshot);
      if (!loop_.started()) continue;
      // The watchdog: the state stream's silence, in the state's own time base.
      const double gap_s = stateGap_s();
      const bool lost = gap_s > params_.state_timeout_s;
      if (lost != stream_lost_) {
        stream_lost_ = lost;
        if (lost)
          ROS_ERROR("hwall_controller_node: robot state stream lost: no /iiwa/joint_states for %.3f s (limit "
                    "~state_timeout_s = %.3f s); no torque command goes out until it is back",
                    gap_s, params_.state_timeout_s);
        else
          ROS_WARN("hwall_controller_node: robot state stream back after %.3f s", longest_gap_s_);
      }
      longest_gap_s_ = lost ? gap_s : 0.0;
      if (lost && !published) {
        const std::int64_t now_ns = steadyNow_ns();
        if (now_ns >= next_lost_status_ns) {
          next_lost_status_ns = now_ns + period_ns;
          publishStatus(last_snapshot_, ros::Time::now(), gap_s);
        }
      }
    }
  }

  // Time since the last state: on the wall clock; under /use_sim_time in sim time (a
  // simulator whose /clock runs without states has lost its stream; one that pauses its
  // /clock pauses the robot with it).
  double stateGap_s() const {
    if (ros::Time::isSimTime()) return std::max(0.0, ros::Time::now().toSec() - loop_.lastStateTime_s());
    return std::max(0.0, static_cast<double>(steadyNow_ns() - loop_.lastStateWall_ns()) * 1e-9);
  }

  void logStartProblems() {
    std::string error;
    {
      std::lock_guard<std::mutex> lock(start_error_mutex_);
      error.swap(start_error_);
    }
    if (!error.empty() && start_throttle_.ready())
      ROS_ERROR("hwall_controller_node: waiting for a good robot state: %s", error.c_str());
    const std::uint64_t rejected = names_rejected_.load(std::memory_order_relaxed);
    if (rejected != names_rejected_logged_ && name_throttle_.ready()) {
      ROS_ERROR("hwall_controller_node: rejected %llu joint states on /iiwa/joint_states: their joint names differ "
                "from the first message's (%s); the driver must keep its names and order",
                static_cast<unsigned long long>(rejected - names_rejected_logged_), joinNames(state_names_).c_str());
      names_rejected_logged_ = rejected;
    }
  }

  void logDrops(const hwall::nodes::StatusSnapshot&) {
    const std::uint64_t dropped = loop_.targetsDropped();
    if (dropped != targets_dropped_logged_ && drop_throttle_.ready()) {
      ROS_WARN("hwall_controller_node: %llu targets replaced by newer ones before the control thread took them "
               "(newest wins; %llu in all): the target source sends faster than the robot's state rate",
               static_cast<unsigned long long>(dropped - targets_dropped_logged_),
               static_cast<unsigned long long>(dropped));
      targets_dropped_logged_ = dropped;
    }
    const std::uint64_t statuses = loop_.statusesDropped();
    if (statuses != statuses_dropped_logged_ && drop_throttle_statuses_.ready()) {
      ROS_WARN("hwall_controller_node: %llu status snapshots dropped: this thread fell behind the control thread",
               static_cast<unsigned long long>(statuses - statuses_dropped_logged_));
      statuses_dropped_logged_ = statuses;
    }
  }

  // Logs each change of mode, and of fault at most once a second.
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

  // The faults of a rejected target: the status then says the problem in words as well.
  static bool isTargetRejection(Fault f) {
    return f == Fault::kTargetNotFinite || f == Fault::kTargetBadKind || f == Fault::kTargetOutOfRange ||
           f == Fault::kTargetBadDoor || f == Fault::kTargetBadYaw || f == Fault::kTargetSampleMismatch ||
           f == Fault::kTargetOutsideMap;
  }

  // gap_s > 0: the state stream is lost (the watchdog's status, stamped now).
  void publishStatus(const hwall::nodes::StatusSnapshot& snapshot, const ros::Time& stamp, double gap_s) {
    last_snapshot_ = snapshot;
    const ControllerStatus& status = snapshot.status;
    hwall::HapticStatus& m = status_msg_;
    m.header.stamp = stamp;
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
    m.period_s = status.timing.period_s;
    m.late_periods = status.timing.late_periods;
    m.work_max_s = status.timing.update_work_max_s;
    m.deadline_misses = status.timing.deadline_misses;
    m.goal_stalled = status.goal_stalled;
    m.hand_separation_m = std::isfinite(status.separation_m) ? status.separation_m : -1.0;  // -1: hand unknown
    m.ssm_speed_limit_mps = std::isfinite(status.approach_speed_limit_mps) ? status.approach_speed_limit_mps : -1.0;
    m.hand_first_brake = status.hand_first_brake;
    m.hand_lost_hold = status.hand_lost_hold;
    m.state_stream_lost = gap_s > 0.0;
    m.state_gap_s = gap_s;
    m.targets_dropped = static_cast<std::uint32_t>(std::min<std::uint64_t>(snapshot.targets_dropped, UINT32_MAX));
    // The controller's fault, then the watchdog's, then the node's own (inputs it refused).
    std::string fault(hwall::control::toString(status.fault));
    if (gap_s > 0.0) {
      char text[160];
      std::snprintf(text, sizeof text,
                    "robot state stream lost for %.2f s (no /iiwa/joint_states; limit ~state_timeout_s %.3f s)", gap_s,
                    params_.state_timeout_s);
      fault.append(fault.empty() ? "" : "; ").append(text);
    }
    if (isTargetRejection(status.fault) && status.target_problem[0] != '\0') fault.append(fault.empty() ? "" : ": ").append(status.target_problem.data());
    target_fault_.appendTo(fault);
    user_fault_.appendTo(fault);
    m.fault = fault;
    status_pub_.publish(m);
  }

  const hwall::model::RobotModel& model_;
  Controller controller_;
  Loop loop_;
  const NodeParams params_;
  const hwall::nodes::RealtimeOutcome realtime_;  // the process's memory lock (main)
  const int n_;
  // The control thread's own.
  std::vector<std::string> state_names_;   // of the first good state message
  std::vector<std::size_t> msg_index_;     // model joint j is message entry msg_index_[j]
  hwall::control::RobotState state_;
  hwall::control::RobotState wrong_size_state_;
  std_msgs::Float64MultiArray command_msg_;
  std::atomic<bool> names_known_{false};
  std::atomic<std::uint64_t> names_rejected_{0};
  std::mutex start_error_mutex_;  // only before the torque stream starts
  std::string start_error_;
  // The other threads'.
  NodeFault target_fault_, user_fault_;
  WallThrottle target_frame_throttle_, user_frame_throttle_;           // target, service thread
  WallThrottle start_throttle_, name_throttle_, fault_throttle_, drop_throttle_, drop_throttle_statuses_;  // status
  hwall::HapticStatus status_msg_;
  hwall::nodes::StatusSnapshot last_snapshot_;
  Mode logged_mode_ = Mode::kIdle;
  Fault logged_fault_ = Fault::kNone;
  std::uint64_t names_rejected_logged_ = 0, targets_dropped_logged_ = 0, statuses_dropped_logged_ = 0;
  bool stream_lost_ = false;
  double longest_gap_s_ = 0.0;
  std::atomic<bool> stop_status_{false};
  std::thread status_thread_;
  // Queues and their threads (declared after everything their callbacks use).
  ros::CallbackQueue control_queue_, target_queue_;
  std::thread control_thread_;
  std::atomic<bool> stop_control_{false}, control_failed_{false};
  ros::AsyncSpinner target_spinner_{1, &target_queue_};
  ros::AsyncSpinner service_spinner_{1};  // the global queue
  ros::Publisher command_pub_, status_pub_;
  ros::Subscriber state_sub_, target_sub_, user_sub_;
  ros::ServiceServer reset_srv_;
};

// ~realtime/priority (int, 80; 0 .. 98; 0: SCHED_OTHER), ~realtime/lock_memory (bool, true),
// ~realtime/required (bool, false): docs/nodes.md "Real-time scheduling".
void readRealtimeParams(const ros::NodeHandle& pnh, NodeParams& params, std::string& errors) {
  if (pnh.hasParam("realtime/priority")) {
    int priority = 0;
    if (!pnh.getParam("realtime/priority", priority)) errors += "  ~realtime/priority must be a whole number\n";
    else params.realtime.priority = priority;
  }
  const int p = params.realtime.priority;
  if (p != 0 && (p < hwall::nodes::kMinFifoPriority || p > hwall::nodes::kMaxFifoPriority))
    errors += "  ~realtime/priority = " + std::to_string(p) + " is outside its valid range 0 .. " +
              std::to_string(hwall::nodes::kMaxFifoPriority) +
              " (0: SCHED_OTHER; 1 .. 98 SCHED_FIFO, 99 is the kernel's own threads')\n";
  for (auto [key, value] : {std::pair<const char*, bool*>{"realtime/lock_memory", &params.realtime.lock_memory},
                            std::pair<const char*, bool*>{"realtime/required", &params.realtime_required}}) {
    if (pnh.hasParam(key) && !pnh.getParam(key, *value)) errors += std::string("  ~") + key + " must be true or false\n";
  }
}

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
  NodeParams params;
  std::string param_errors;
  hwall::nodes::readInRange(pnh, kStatusRate, params.status_rate_hz, param_errors);
  hwall::nodes::readInRange(pnh, kStateTimeout, params.state_timeout_s, param_errors);
  readRealtimeParams(pnh, params, param_errors);
  std::string config_errors;
  const ControllerConfig config = readConfig(pnh, config_errors);
  param_errors += config_errors;
  if (!param_errors.empty()) {
    ROS_FATAL("hwall_controller_node: bad parameters (see docs/nodes.md and launch_ros1/config/controller.yaml):\n%s",
              param_errors.c_str());
    return EXIT_FAILURE;
  }

  // Memory first, before the model and the map are allocated (MCL_FUTURE locks them as they come).
  hwall::nodes::RealtimeOutcome memory;
  hwall::nodes::lockProcessMemory(params.realtime, hwall::nodes::readRealtimePermissions(), hwall::nodes::RealtimeCalls{},
                                  memory);
  if (!memory.warnings.empty()) {
    ROS_WARN("hwall_controller_node: %s", memory.warnings.c_str());
    if (params.realtime_required) {
      ROS_FATAL("hwall_controller_node: ~realtime/required is true and the memory lock was refused (above)");
      return EXIT_FAILURE;
    }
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
    hwall::map::MapData map_data = hwall::map::readMapFile(map_path);
    // A map of another URDF claims points this arm cannot reach: refuse it before anything moves.
    hwall::map::requireMapMatchesUrdf(map_data, map_path, urdf_path);
    // ... and a map built with other collision settings (or none) promises poses this rig
    // is not configured to allow.
    hwall::nodes::requireMapMatchesCollisionParams(pnh, map_data, map_path);
    auto map = std::make_shared<const hwall::map::ReachabilityLookup>(std::move(map_data));
    node = std::make_unique<ControllerNode>(nh, pnh, *model, std::move(map), config, params, memory);
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_controller_node: %s", error.what());
    return EXIT_FAILURE;
  }
  ROS_INFO("hwall_controller_node: %s, map %s, %d joints; waiting for /iiwa/joint_states", urdf_path.c_str(),
           map_path.c_str(), model->numJoints());
  // What goes out on the command topic (docs/real_robot.md): said once, loudly, at start.
  if (config.dry_run != 0)
    ROS_WARN("hwall_controller_node: DRY RUN (~dry_run): everything is computed, but the command is %s; the board "
             "will not move",
             config.robot_compensates_gravity != 0 ? "ZERO (~robot_compensates_gravity: the robot holds itself)"
                                                    : "the gravity torque g(q) only");
  else
    ROS_INFO("hwall_controller_node: the torque command %s g(q) (~robot_compensates_gravity = %d)",
             config.robot_compensates_gravity != 0 ? "excludes (the robot compensates gravity itself)" : "includes",
             config.robot_compensates_gravity);
  return node->run() ? EXIT_SUCCESS : EXIT_FAILURE;
}
