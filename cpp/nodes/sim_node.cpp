// hwall_sim_node: the rig simulated in DART (hwall::sim::RigWorld), driven like the real iiwa
// in torque mode, on its own sim time.
//   ~urdf_path (string, required)            the rig's URDF (description/hwall_rig.urdf)
//   ~time_step_s (double, 0.001)             physics step = publishing period, sim time
//   ~real_time_factor (double, 1.0)          sim seconds per wall second: 1 = locked to real
//                                            time, 5 = five times faster; 0 = as fast as it can
//   ~clock_period_s (double, time_step_s)    /clock at most this often (sim time): every step
//                                            by default; coarser relieves every sim-time node
//   ~tf_period_s (double, 0.01)              the rig's links on /tf at most this often (sim
//                                            time; world -> cart -> ... -> panel); 0: off
//   ~lockstep_timeout_s (double, 0)          > 0: lockstep with the controller: after each
//                                            state, wait (wall time, at most this long) for
//                                            the next torque command before stepping, so
//                                            the loop has exactly one step of command delay
//                                            however loaded the machine; with
//                                            real_time_factor 0 it runs as fast as the
//                                            controller answers. 0: free-running
//   ~duration_s (double, 0)                  stop after this much sim time (0: run until
//                                            shut down); logs the real-time factor reached
//   The rig's parameters, ~urdf_path and ~time_step_s above and ~q0_rad .. ~room below, are
//   hwall::sim::visitRigWorldFields's list (rig_world_fields.hpp: names, ranges, meanings),
//   read here by RigParamReader and by the benchmarks' YAML loader from the same sim.yaml:
//   a wrong type or an out-of-range value stops the node naming the parameter.
//   ~q0_rad (7 doubles, zeros)               initial configuration, at rest
//   ~joint_damping_Nm_s_rad (7 doubles, zeros), ~joint_coulomb_friction_Nm (7 doubles, zeros)
//   ~link_mass_scale ({link: factor}, none), ~random_link_mass_error (double, 0)  model error
//   ~command_timeout_s (double, 0.01)        older commands are stale: zero torque
//   ~torque_sensor/noise_sigma_Nm, ~torque_sensor/resolution_Nm (double, 0),
//   ~torque_sensor/bias_Nm (7 doubles, zeros)
//   ~seed (int, 1), ~self_collision (bool, true), ~room (bool, true: floor and walls)
//   The realism parts (docs/simulator.md; all off by default = the ideal rig, all on in
//   launch_ros1/config/sim.yaml): ~elastic_joints/..., ~command_link/...,
//   ~torque_rate_limit_Nm_s, ~safety/..., ~brakes (see rig_world_fields.hpp)
//   ~publish_user_truth (bool, true)         with a user: publish /hwall/user (hwall/UserState)
//                                            from the simulated user's TRUTH, base frame,
//                                            confidence 1, until the depth-camera tracker
//                                            exists; false: leave /hwall/user to a tracker
//   ~user_period_s (double, 0.01)            /hwall/user at most this often (sim time; at
//                                            most 1/30 s: the tracker's contract is >= 30 Hz)
//   ~scenario_path (string, "")              the simulated user's scenario (YAML,
//                                            scenarios/*.yaml); empty: no user
//   ~session_path (string, "")               instead: a session file (sessions/*.yaml), whose
//                                            `scenario:` is the user's (session.launch)
//   ~camera/enabled (bool, false)            the simulated Kinect; ~camera/rate_hz (30),
//   ~camera/noise (bool, true), ~camera/seed (int, 1), ~camera/eye_m and ~camera/target_m
//                                            (3 doubles each, world frame; default: the
//                                            Kinect pose of hwall::sim::defaultKinectPose)
//   ~camera/pose_error_m (3 doubles, zeros), ~camera/pose_error_rad (3 doubles, zeros: a
//                                            rotation vector)  the camera's mounting error, in
//                                            its optical frame: it renders from the nominal
//                                            pose (eye/target) times this error, while /tf_static
//                                            carries the nominal pose (what a tape measured):
//                                            what `hwall calibrate camera` has to find. The true
//                                            pose is on /hwall/sim/camera_truth (latched,
//                                            geometry_msgs/PoseStamped, iiwa_link_0; evaluation only)
//   ~camera/publish_tf (bool, true)          false: world -> camera_link is left to another node
//                                            (a calibration's, launch arg camera_calibration);
//                                            camera_link -> the optical frame is still published
// Subscribes /iiwa/command/joint_torque (std_msgs/Float64MultiArray, 7 values, N m; a wrong
// length or a non-finite value is rejected with a throttled error and the arm gets zero
// torque). With a user, also /hwall/sim/user_command (std_msgs/String): one scenario action in
// the scenario file's YAML (e.g. "{reach: {to: [0.85, 0, 1.25], palm_normal: [-1, 0, 0],
// duration_s: 0.8}}"), started at the next step, cutting the running one short
// (SimulatedUser::command; the virtual user of hwall_py/vr drives the user so); a bad one is
// refused with the parser's message. Publishes /clock and /iiwa/joint_states (position, velocity, effort = torque
// sensor reading) after every physics step, stamped with sim time; with a user, also
// /hwall/sim/truth (hwall/SimTruth, evaluation only) every step; with the camera,
// /camera/depth/points (organised PointCloud2 in camera_depth_optical_frame) at its rate and
// the camera's pose on /tf_static (world -> camera_link -> camera_depth_optical_frame); the
// rig's links on /tf. With a user and ~publish_user_truth, /hwall/user (simulator truth).
// Service ~release_safety_stop (std_srvs/Trigger): acknowledges a KUKA-like safety stop
// (RigWorld::releaseSafetyStop); the brakes then stay until the next valid command. Safety
// stops and brake changes are logged (ROS_WARN) with their reason.
// Run with /use_sim_time true for every other node (launch_ros1/sim.launch sets it).
// The node only wires parameters and topics: the physics lives in hwall_sim.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>

#include <dart/dynamics/BodyNode.hpp>

#include "hwall/SimTruth.h"
#include "hwall/UserState.h"
#include "hwall/sim/depth_camera.hpp"
#include "hwall/sim/rig_truth.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/rig_world_fields.hpp"
#include "hwall/sim/rig_world_yaml.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/scripted_targets.hpp"
#include "hwall/sim/user.hpp"
#include "pose_msg.hpp"
#include "unknown_params.hpp"

namespace {

// Reads an optional list parameter into `out` (left empty when the parameter is absent).
bool readVector(const ros::NodeHandle& pnh, const std::string& name, Eigen::VectorXd& out) {
  if (!pnh.hasParam(name)) return true;
  std::vector<double> values;
  if (!pnh.getParam(name, values)) {
    ROS_FATAL("hwall_sim_node: parameter ~%s must be a list of numbers (one per joint)", name.c_str());
    return false;
  }
  out = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return true;
}


// Reads each rig field (hwall::sim::visitRigWorldFields) from the private ROS parameter of
// the same name; an absent parameter keeps the default. ok turns false (after a ROS_FATAL
// naming the parameter, its range and its meaning) on a wrong type or an out-of-range value.
struct RigParamReader {
  const ros::NodeHandle& pnh;
  bool ok = true;

  void bad(const hwall::sim::RigField& f, const std::string& what) {
    ROS_FATAL("hwall_sim_node: parameter ~%s %s (%s)", f.name, what.c_str(), f.doc);
    ok = false;
  }
  void check(const hwall::sim::RigField& f, double v) {
    if (!hwall::sim::inRange(f, v)) {
      const std::string range = hwall::sim::rangeText(f);
      bad(f, "= " + std::to_string(v) + " must be finite" + (range.empty() ? "" : " and " + range));
    }
  }
  void operator()(const hwall::sim::RigField& f, double& value) {
    if (!pnh.hasParam(f.name)) return;
    if (!pnh.getParam(f.name, value)) return bad(f, "must be a number");
    check(f, value);
  }
  void operator()(const hwall::sim::RigField& f, bool& value) {
    if (pnh.hasParam(f.name) && !pnh.getParam(f.name, value)) bad(f, "must be true or false");
  }
  void operator()(const hwall::sim::RigField& f, std::uint64_t& value) {
    if (!pnh.hasParam(f.name)) return;
    int v = 0;
    if (!pnh.getParam(f.name, v) || v < 0) return bad(f, "must be an integer >= 0");
    value = static_cast<std::uint64_t>(v);
  }
  void operator()(const hwall::sim::RigField& f, std::string& value) {
    if (pnh.hasParam(f.name) && !pnh.getParam(f.name, value)) bad(f, "must be a string");
  }
  void operator()(const hwall::sim::RigField& f, Eigen::VectorXd& value) {
    if (!pnh.hasParam(f.name)) return;
    if (!readVector(pnh, f.name, value)) return void(ok = false);
    if (value.size() != 0 && value.size() != 7)
      return bad(f, "must be a list of 7 numbers (one per joint, iiwa_joint_1..7) or empty");
    for (Eigen::Index i = 0; i < value.size(); ++i) check(f, value[i]);
  }
  void operator()(const hwall::sim::RigField& f, std::map<std::string, double>& value) {
    if (!pnh.hasParam(f.name)) return;
    if (!pnh.getParam(f.name, value)) return bad(f, "must be a map {link name: factor}, e.g. {iiwa_link_4: 1.1}");
    for (const auto& [link, factor] : value) check(f, factor);
  }
};

// Parameters under the node's namespace that are neither a rig field nor the node's own
// (hwall::sim::simNodeOwnKeys), which stop the node.
std::string unknownParams(const ros::NodeHandle& pnh) {
  std::vector<std::string> known = hwall::sim::simNodeOwnKeys();
  hwall::sim::RigWorldConfig defaults;
  hwall::sim::visitRigWorldFields(defaults, [&](const hwall::sim::RigField& f, const auto&) { known.emplace_back(f.name); });
  std::string errors;
  for (const std::string& key : hwall::nodes::unknownPrivateParams(pnh, known)) errors += " ~" + key;
  return errors.empty() ? "" : "not parameters of this node (a typo? see launch_ros1/config/sim.yaml):" + errors;
}

geometry_msgs::TransformStamped toTransform(const Eigen::Isometry3d& X_ParentChild, const std::string& parent,
                                            const std::string& child) {
  geometry_msgs::TransformStamped msg;
  msg.header.frame_id = parent;
  msg.child_frame_id = child;
  geometry_msgs::Pose pose;
  hwall::nodes::toPoseMsg(X_ParentChild, pose);
  msg.transform.translation.x = pose.position.x;
  msg.transform.translation.y = pose.position.y;
  msg.transform.translation.z = pose.position.z;
  msg.transform.rotation = pose.orientation;
  return msg;
}

struct CameraOptions {
  bool enabled = false;
  double rate_hz = 30.0;
  hwall::sim::DepthCameraParams params;
  Eigen::Isometry3d X_WorldCamera = hwall::sim::defaultKinectPose();  // nominal: what tf says
  Eigen::Isometry3d X_CameraTrueCamera = Eigen::Isometry3d::Identity();  // the mounting error
  bool publish_tf = true;
};

class SimNode {
 public:
  SimNode(ros::NodeHandle& nh, const hwall::sim::RigWorldConfig& config, double real_time_factor,
          double clock_period_s, double tf_period_s, double duration_s, const std::string& scenario_path,
          const CameraOptions& camera, double lockstep_timeout_s, bool publish_user_truth, double user_period_s)
      : rig_(config),
        user_period_s_(user_period_s),
        real_time_factor_(real_time_factor),
        lockstep_timeout_s_(lockstep_timeout_s),
        clock_period_s_(clock_period_s),
        tf_period_s_(tf_period_s),
        duration_s_(duration_s) {
    if (tf_period_s_ > 0.0) {
      tf_pub_ = nh.advertise<tf2_msgs::TFMessage>("/tf", 100);
      const dart::dynamics::SkeletonPtr& skeleton = rig_.skeleton();
      for (std::size_t b = 0; b < skeleton->getNumBodyNodes(); ++b) {
        const dart::dynamics::BodyNode* body = skeleton->getBodyNode(b);
        const dart::dynamics::BodyNode* parent = body->getParentBodyNode();
        tf_msg_.transforms.push_back(
            toTransform(Eigen::Isometry3d::Identity(), parent ? parent->getName() : "world", body->getName()));
      }
    }
    if (!scenario_path.empty()) {
      user_ = std::make_unique<hwall::sim::SimulatedUser>(hwall::sim::parseScenarioFile(scenario_path));
      user_->addTo(*rig_.world());
      // 1 s of the 1 kHz truth per subscriber link: a recorder (rosbag's queue is 100) that the
      // scheduler holds back for longer than 0.1 s would otherwise lose messages at this end.
      truth_pub_ = nh.advertise<hwall::SimTruth>("/hwall/sim/truth", 1000);
      if (publish_user_truth) user_pub_ = nh.advertise<hwall::UserState>("/hwall/user", 10);
      user_command_sub_ = nh.subscribe("/hwall/sim/user_command", 100, &SimNode::onUserCommand, this,
                                       ros::TransportHints().tcpNoDelay());
    }
    release_service_ = ros::NodeHandle("~").advertiseService("release_safety_stop", &SimNode::onReleaseSafetyStop, this);
    if (camera.enabled) {
      // It renders from where it really is; tf says where it was meant to be.
      const Eigen::Isometry3d X_WorldTrueCamera = camera.X_WorldCamera * camera.X_CameraTrueCamera;
      camera_ = std::make_unique<hwall::sim::DepthCamera>(camera.params, X_WorldTrueCamera);
      camera_period_s_ = 1.0 / camera.rate_hz;
      cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("/camera/depth/points", 2);
      tf_static_pub_ = nh.advertise<tf2_msgs::TFMessage>("/tf_static", 1, /*latch=*/true);
      // The optical frame's pose, split ROS-style into camera_link (x forward, z up) and the
      // fixed optical rotation (z forward, x right, y down).
      Eigen::Isometry3d X_LinkOptical = Eigen::Isometry3d::Identity();
      X_LinkOptical.linear() = hwall::sim::R_CameraLinkOptical();
      // Without publish_tf only the driver's part (camera_link -> optical), as a real camera's
      // driver does: where camera_link is comes from the calibration's node.
      tf2_msgs::TFMessage tf;
      if (camera.publish_tf)
        tf.transforms.push_back(toTransform(camera.X_WorldCamera * X_LinkOptical.inverse(), "world", "camera_link"));
      tf.transforms.push_back(toTransform(X_LinkOptical, "camera_link", "camera_depth_optical_frame"));
      tf_static_pub_.publish(tf);
      const dart::dynamics::BodyNode* base = rig_.skeleton()->getBodyNode("iiwa_link_0");
      if (base) {
        geometry_msgs::PoseStamped truth;
        truth.header.frame_id = "iiwa_link_0";
        hwall::nodes::toPoseMsg(base->getWorldTransform().inverse() * X_WorldTrueCamera, truth.pose);
        camera_truth_pub_ = nh.advertise<geometry_msgs::PoseStamped>("/hwall/sim/camera_truth", 1, /*latch=*/true);
        camera_truth_pub_.publish(truth);
      }
      makeCloudMessage(camera.params.width, camera.params.height);
    }
    clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 100);  // 0.2 s of steps: a subscriber that stalls briefly loses nothing
    joint_pub_ = nh.advertise<sensor_msgs::JointState>("/iiwa/joint_states", 100);
    command_sub_ = nh.subscribe("/iiwa/command/joint_torque", 10, &SimNode::onCommand, this,
                                ros::TransportHints().tcpNoDelay());
    joint_msg_.name = rig_.jointNames();
    joint_msg_.position.resize(rig_.numJoints());
    joint_msg_.velocity.resize(rig_.numJoints());
    joint_msg_.effort.resize(rig_.numJoints());
    command_Nm_.resize(rig_.numJoints());
  }

  void run() {
    publish(rig_.state());  // the initial state at t = 0, before the first step
    const auto wall_start = std::chrono::steady_clock::now();
    const double sim_start_s = rig_.time_s();
    while (ros::ok() && !(duration_s_ > 0.0 && rig_.time_s() >= duration_s_ - 1e-9)) {
      ros::spinOnce();  // deliver the commands that arrived since the last step
      if (user_) user_->preStep(rig_.time_s());
      const hwall::sim::RigState& state = rig_.step();
      if (user_) user_->postStep(*rig_.world());
      publish(state);
      logRigEvents(state);
      if (user_) publishTruth(state);
      if (camera_ && state.time_s + 1e-9 >= next_frame_s_) {
        next_frame_s_ += camera_period_s_;
        publishCloud(state);
      }
      if (lockstep_timeout_s_ > 0.0) waitForCommand();
      if (real_time_factor_ > 0.0) {
        const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                          std::chrono::duration<double>((state.time_s - sim_start_s) /
                                                                        real_time_factor_));
        std::this_thread::sleep_until(due);
      }
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    ROS_INFO("hwall_sim_node: simulated %.3f s in %.3f s of wall time (real-time factor %.2f)",
             rig_.time_s() - sim_start_s, wall_s, (rig_.time_s() - sim_start_s) / wall_s);
  }

 private:
  // Lockstep: the command that answers the state just published, or the timeout (then the
  // step goes ahead; a controller that stopped answering gets stale, i.e. zero, torque).
  void waitForCommand() {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(lockstep_timeout_s_));
    const std::uint64_t before = commands_received_;
    while (ros::ok() && commands_received_ == before && std::chrono::steady_clock::now() < deadline)
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.0002));
  }

  // One live action for the simulated user, at the next step's time.
  void onUserCommand(const std_msgs::String::ConstPtr& msg) {
    try {
      hwall::sim::Scenario one =
          hwall::sim::parseScenarioString("actions: [" + msg->data + "]", "/hwall/sim/user_command");
      if (one.actions.size() != 1) throw std::invalid_argument("give exactly one action");
      user_->command(one.actions.front(), rig_.time_s());
    } catch (const std::exception& e) {
      ROS_ERROR("hwall_sim_node: /hwall/sim/user_command '%s' refused: %s", msg->data.c_str(), e.what());
    }
  }

  void onCommand(const std_msgs::Float64MultiArray::ConstPtr& msg) {
    ++commands_received_;
    command_Nm_.resize(static_cast<Eigen::Index>(msg->data.size()));
    for (std::size_t i = 0; i < msg->data.size(); ++i) command_Nm_[static_cast<Eigen::Index>(i)] = msg->data[i];
    const hwall::sim::CommandResult result = rig_.setJointTorqueCommand(command_Nm_);
    if (result != hwall::sim::CommandResult::kAccepted) {
      // At most one error a second per kind of problem, on the wall clock (ROS_ERROR_THROTTLE
      // follows ros::Time, i.e. this node's own /clock, which may run many times faster).
      const auto now = std::chrono::steady_clock::now();
      auto& last = last_error_[static_cast<std::size_t>(result)];
      if (now - last >= std::chrono::seconds(1)) {
        last = now;
        ROS_ERROR("hwall_sim_node: rejected a joint torque command on /iiwa/command/joint_torque (%s: got %zu "
                  "values, need %d finite torques in N m, order iiwa_joint_1..7); applying zero torque until "
                  "a valid command arrives",
                  hwall::sim::toString(result), msg->data.size(), rig_.numJoints());
      }
    }
  }

  void publish(const hwall::sim::RigState& state) {
    const ros::Time stamp(state.time_s);
    if (state.time_s + 1e-9 >= next_clock_s_) {
      next_clock_s_ = state.time_s + clock_period_s_;
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    joint_msg_.header.stamp = stamp;
    for (int j = 0; j < rig_.numJoints(); ++j) {
      joint_msg_.position[j] = state.q_rad[j];
      joint_msg_.velocity[j] = state.qdot_rad_s[j];
      joint_msg_.effort[j] = state.tau_measured_Nm[j];
    }
    joint_pub_.publish(joint_msg_);
    if (tf_period_s_ > 0.0 && state.time_s + 1e-9 >= next_tf_s_) {
      next_tf_s_ = state.time_s + tf_period_s_;
      const dart::dynamics::SkeletonPtr& skeleton = rig_.skeleton();
      for (std::size_t b = 0; b < skeleton->getNumBodyNodes(); ++b) {
        // Parent body -> body (the root's parent is the world).
        const dart::dynamics::BodyNode* body = skeleton->getBodyNode(b);
        geometry_msgs::TransformStamped& tf = tf_msg_.transforms[b];
        const geometry_msgs::TransformStamped fresh =
            toTransform(body->getRelativeTransform(), tf.header.frame_id, tf.child_frame_id);
        tf.transform = fresh.transform;
        tf.header.stamp = stamp;
      }
      tf_pub_.publish(tf_msg_);
    }
  }

  bool onReleaseSafetyStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
    response.success = rig_.releaseSafetyStop();
    response.message = response.success ? "safety stop released; the brakes stay until the next valid command"
                       : rig_.state().safety_stopping ? "the STOP 1 braking is still running; try again when the arm is at rest"
                                                      : "no safety stop in force";
    ROS_INFO("hwall_sim_node: ~release_safety_stop: %s", response.message.c_str());
    return true;
  }

  // A safety stop, and the brakes engaging or releasing, each logged once with the reason.
  void logRigEvents(const hwall::sim::RigState& state) {
    if (state.safety_stop && !logged_safety_stop_) {
      ROS_WARN("hwall_sim_node: SAFETY STOP at t = %.3f s: %s (point/joint %d, value %.3f); call ~release_safety_stop "
               "to acknowledge", state.time_s, hwall::sim::toString(state.safety_violation.reason),
               state.safety_violation.joint, state.safety_violation.value);
    }
    logged_safety_stop_ = state.safety_stop;
    if (state.brakes_engaged != logged_brakes_) {
      ROS_WARN("hwall_sim_node: brakes %s at t = %.3f s%s%s", state.brakes_engaged ? "ENGAGED" : "released", state.time_s,
               state.brakes_engaged ? ": " : "", state.brakes_engaged ? hwall::sim::toString(state.brake_reason) : "");
      logged_brakes_ = state.brakes_engaged;
    }
  }

  void publishTruth(const hwall::sim::RigState& state) {
    const hwall::sim::RigTruth truth = hwall::sim::rigTruth(rig_, user_->truth());
    if (user_pub_ && state.time_s + 1e-9 >= next_user_s_) {
      // The tracker's message, filled from the simulator's TRUTH (not a measurement).
      next_user_s_ = state.time_s + user_period_s_;
      hwall::UserState user;
      user.header.stamp = ros::Time(state.time_s);
      user.header.frame_id = "iiwa_link_0";
      hwall::nodes::toXyzMsg(truth.X_BaseHead.translation(), user.head_m);
      hwall::nodes::toXyzMsg(truth.X_BasePalm.translation(), user.palm_m);
      const Eigen::Matrix3d R_BaseWorld =
          rig_.skeleton()->getBodyNode("iiwa_link_0")->getWorldTransform().linear().transpose();
      const Eigen::Vector3d v = R_BaseWorld * user_->truth().v_WorldPalm;
      hwall::nodes::toXyzMsg(v, user.palm_velocity_mps);
      const Eigen::Vector3d n = truth.X_BasePalm.linear().col(2);  // the palm frame's z: its normal
      hwall::nodes::toXyzMsg(n, user.palm_normal);
      user.confidence = 1.0f;
      user_pub_.publish(user);
    }
    hwall::SimTruth msg;
    msg.header.stamp = ros::Time(state.time_s);
    msg.header.frame_id = "iiwa_link_0";
    hwall::nodes::toPoseMsg(truth.X_BaseHead, msg.head);
    hwall::nodes::toPoseMsg(truth.X_BasePalm, msg.palm);
    msg.contact_wrench_panel.force.x = truth.f_Panel_N.x();
    msg.contact_wrench_panel.force.y = truth.f_Panel_N.y();
    msg.contact_wrench_panel.force.z = truth.f_Panel_N.z();
    msg.contact_wrench_panel.torque.x = truth.tau_Panel_Nm.x();
    msg.contact_wrench_panel.torque.y = truth.tau_Panel_Nm.y();
    msg.contact_wrench_panel.torque.z = truth.tau_Panel_Nm.z();
    msg.in_contact = truth.in_contact;
    truth_pub_.publish(msg);
  }

  void makeCloudMessage(int width, int height) {
    cloud_msg_.header.frame_id = "camera_depth_optical_frame";
    cloud_msg_.width = static_cast<std::uint32_t>(width);
    cloud_msg_.height = static_cast<std::uint32_t>(height);
    for (const char* name : {"x", "y", "z"}) {
      sensor_msgs::PointField field;
      field.name = name;
      field.offset = static_cast<std::uint32_t>(4 * cloud_msg_.fields.size());
      field.datatype = sensor_msgs::PointField::FLOAT32;
      field.count = 1;
      cloud_msg_.fields.push_back(field);
    }
    cloud_msg_.is_bigendian = false;
    cloud_msg_.point_step = 12;
    cloud_msg_.row_step = cloud_msg_.point_step * cloud_msg_.width;
    cloud_msg_.is_dense = false;  // NaN where the camera has no return
    cloud_msg_.data.resize(static_cast<std::size_t>(cloud_msg_.row_step) * cloud_msg_.height);
  }

  void publishCloud(const hwall::sim::RigState& state) {
    camera_->render(*rig_.world(), cloud_);
    static_assert(sizeof(Eigen::Vector3f) == 12, "points are packed x, y, z floats");
    std::memcpy(cloud_msg_.data.data(), cloud_.points.data(), cloud_msg_.data.size());
    cloud_msg_.header.stamp = ros::Time(state.time_s);
    cloud_pub_.publish(cloud_msg_);
  }

  hwall::sim::RigWorld rig_;
  double user_period_s_;
  double next_user_s_ = 0.0;
  ros::Publisher user_pub_;
  ros::ServiceServer release_service_;
  bool logged_safety_stop_ = false;
  bool logged_brakes_ = false;
  double real_time_factor_;
  double lockstep_timeout_s_;
  std::uint64_t commands_received_ = 0;
  double clock_period_s_;
  double tf_period_s_;
  double duration_s_;
  double next_clock_s_ = 0.0;
  double next_tf_s_ = 0.0;
  tf2_msgs::TFMessage tf_msg_;
  ros::Publisher tf_pub_;
  std::unique_ptr<hwall::sim::SimulatedUser> user_;
  std::unique_ptr<hwall::sim::DepthCamera> camera_;
  double camera_period_s_ = 1.0 / 30.0;
  double next_frame_s_ = 0.0;
  hwall::sim::DepthCloud cloud_;
  sensor_msgs::PointCloud2 cloud_msg_;
  ros::Publisher truth_pub_, cloud_pub_, tf_static_pub_, camera_truth_pub_;
  ros::Publisher clock_pub_, joint_pub_;
  ros::Subscriber command_sub_;
  ros::Subscriber user_command_sub_;
  sensor_msgs::JointState joint_msg_;
  Eigen::VectorXd command_Nm_;
  std::array<std::chrono::steady_clock::time_point, 3> last_error_{};  // per CommandResult
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "hwall_sim_node");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  // The rig's fields: the one list of rig_world_fields.hpp (the YAML loader of the
  // benchmarks reads the same list from the same sim.yaml).
  hwall::sim::RigWorldConfig config;
  {
    RigParamReader reader{pnh};
    hwall::sim::visitRigWorldFields(config, reader);
    if (!reader.ok) return EXIT_FAILURE;
  }
  if (const std::string unknown = unknownParams(pnh); !unknown.empty()) {
    ROS_FATAL("hwall_sim_node: %s", unknown.c_str());
    return EXIT_FAILURE;
  }
  if (config.urdf_path.empty()) {
    ROS_FATAL("hwall_sim_node: parameter ~urdf_path is not set; give the rig's URDF "
              "(e.g. _urdf_path:=$(rospack find hwall)/description/hwall_rig.urdf)");
    return EXIT_FAILURE;
  }
  const double real_time_factor = pnh.param("real_time_factor", 1.0);
  if (!(std::isfinite(real_time_factor) && real_time_factor >= 0.0)) {
    ROS_FATAL("hwall_sim_node: ~real_time_factor must be >= 0 (1 = real time, 0 = as fast as possible), got %g",
              real_time_factor);
    return EXIT_FAILURE;
  }

  const double clock_period_s = pnh.param("clock_period_s", config.time_step_s);
  const double tf_period_s = pnh.param("tf_period_s", 0.01);
  const double duration_s = pnh.param("duration_s", 0.0);
  if (!(std::isfinite(clock_period_s) && clock_period_s >= 0.0) || !(std::isfinite(tf_period_s) && tf_period_s >= 0.0) ||
      !(std::isfinite(duration_s) && duration_s >= 0.0)) {
    ROS_FATAL("hwall_sim_node: ~clock_period_s, ~tf_period_s and ~duration_s must be >= 0 s, got %g, %g and %g",
              clock_period_s, tf_period_s, duration_s);
    return EXIT_FAILURE;
  }
  const double lockstep_timeout_s = pnh.param("lockstep_timeout_s", 0.0);
  if (!(std::isfinite(lockstep_timeout_s) && lockstep_timeout_s >= 0.0)) {
    ROS_FATAL("hwall_sim_node: ~lockstep_timeout_s must be >= 0 s (0: free-running; e.g. 0.05 to wait for the "
              "controller's command after every step), got %g", lockstep_timeout_s);
    return EXIT_FAILURE;
  }
  std::string scenario_path = pnh.param("scenario_path", std::string());
  // A session names its scenario (the one place): read it with the target source's parser.
  const std::string session_path = pnh.param("session_path", std::string());
  if (!session_path.empty()) {
    if (!scenario_path.empty()) {
      ROS_FATAL("hwall_sim_node: both ~session_path and ~scenario_path are set; give one (a session file names "
                "its scenario)");
      return EXIT_FAILURE;
    }
    try {
      scenario_path = hwall::sim::parseSessionFile(session_path).scenario_path;
    } catch (const std::exception& error) {
      ROS_FATAL("hwall_sim_node: %s", error.what());
      return EXIT_FAILURE;
    }
  }
  CameraOptions camera;
  camera.enabled = pnh.param("camera/enabled", false);
  camera.rate_hz = pnh.param("camera/rate_hz", camera.rate_hz);
  camera.params.noise = pnh.param("camera/noise", camera.params.noise);
  camera.params.seed = static_cast<std::uint64_t>(pnh.param("camera/seed", 1));
  if (!(std::isfinite(camera.rate_hz) && camera.rate_hz > 0.0)) {
    ROS_FATAL("hwall_sim_node: ~camera/rate_hz must be > 0 (a Kinect runs at 30), got %g", camera.rate_hz);
    return EXIT_FAILURE;
  }
  if (pnh.hasParam("camera/eye_m") || pnh.hasParam("camera/target_m")) {
    Eigen::VectorXd eye, target;
    if (!readVector(pnh, "camera/eye_m", eye) || !readVector(pnh, "camera/target_m", target)) return EXIT_FAILURE;
    if (eye.size() != 3 || target.size() != 3 || (eye - target).norm() < 1e-3) {
      ROS_FATAL("hwall_sim_node: give both ~camera/eye_m and ~camera/target_m as 3 numbers (world frame, m), "
                "at distinct points");
      return EXIT_FAILURE;
    }
    camera.X_WorldCamera = hwall::sim::cameraLookAt(eye, target);
  }
  {
    Eigen::VectorXd error_m, error_rad;
    if (!readVector(pnh, "camera/pose_error_m", error_m) || !readVector(pnh, "camera/pose_error_rad", error_rad))
      return EXIT_FAILURE;
    if ((error_m.size() != 0 && error_m.size() != 3) || (error_rad.size() != 0 && error_rad.size() != 3) ||
        !error_m.allFinite() || !error_rad.allFinite()) {
      ROS_FATAL("hwall_sim_node: ~camera/pose_error_m and ~camera/pose_error_rad are 3 finite numbers each "
                "(a translation in m and a rotation vector in rad, in the camera's optical frame), e.g. "
                "[0.03, -0.02, 0.01] and [0.0, 0.03, 0.0]");
      return EXIT_FAILURE;
    }
    if (error_m.size() == 3) camera.X_CameraTrueCamera.translation() = error_m;
    if (error_rad.size() == 3 && error_rad.norm() > 0.0)
      camera.X_CameraTrueCamera.linear() = Eigen::AngleAxisd(error_rad.norm(), error_rad.normalized()).toRotationMatrix();
  }
  camera.publish_tf = pnh.param("camera/publish_tf", true);

  const bool publish_user_truth = pnh.param("publish_user_truth", true);
  const double user_period_s = pnh.param("user_period_s", 0.01);
  if (!(std::isfinite(user_period_s) && user_period_s > 0.0 && user_period_s <= 1.0 / 30.0 + 1e-12)) {
    ROS_FATAL("hwall_sim_node: ~user_period_s must be in (0, 1/30] s (/hwall/user at 30 Hz or more), got %g",
              user_period_s);
    return EXIT_FAILURE;
  }
  std::unique_ptr<SimNode> node;
  try {
    node = std::make_unique<SimNode>(nh, config, real_time_factor, clock_period_s, tf_period_s, duration_s,
                                     scenario_path, camera, lockstep_timeout_s, publish_user_truth, user_period_s);
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_sim_node: %s", error.what());
    return EXIT_FAILURE;
  }
  ROS_INFO("hwall_sim_node: %s, step %.4f s, %s, %s, user: %s, camera: %s", config.urdf_path.c_str(),
           config.time_step_s,
           real_time_factor > 0.0 ? ("real time x " + std::to_string(real_time_factor)).c_str()
                                  : "as fast as possible",
           lockstep_timeout_s > 0.0 ? "lockstep with the torque commands" : "free-running",
           scenario_path.empty() ? "none" : scenario_path.c_str(), camera.enabled ? "on" : "off");
  node->run();
  return EXIT_SUCCESS;
}
