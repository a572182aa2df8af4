// hwall_target_source_node: the scripted VR side of a simulated session. Reads a session
// (sessions/*.yaml: which virtual walls and doors the simulated user touches, and when) and
// turns the user's palm and gaze into haptic targets (hwall::sim::ScriptedTargetSource).
//   ~session_path (string, required)     the session file; it names the scenario (resolved
//                                        against its folder), which the simulator reads from
//                                        the same file (one timeline for both nodes)
//   ~rate_hz (double, 100)               /hwall/target this often (sim time), and at once
//                                        whenever the target changes
//   ~velocity_window_s (double, 0.02)    truth's palm velocity: backward difference over this window
//   ~hand_source (string, "user")        where the palm comes from: "user" = /hwall/user
//                                        (hwall/UserState: the tracker's palm and velocity, the
//                                        last tracked one held at confidence 0), "truth" = the
//                                        simulator's palm on /hwall/sim/truth (session.launch
//                                        tracking:=truth)
// Subscribes /hwall/sim/truth (hwall/SimTruth, in the robot base frame): the session's clock
// and the head's pose and gaze (the headset's, which a VR rig has from the HMD, not from the
// depth camera: the camera gives no gaze), and with hand_source "truth" the palm; with "user"
// /hwall/user too (base frame). Until /hwall/user has tracked a palm the palm is unknown: the
// head's position stands in, at rest (no palm extrapolation; the gaze decides). Publishes
// /hwall/target (hwall/HapticTarget, frame iiwa_link_0; kind NONE between targets).
// Sets /hwall/session/{name, scenario_path, duration_s, end_s, targets} (duration_s: the
// scenario's length; end_s: when this node ends, duration_s + the session's end margin;
// targets: per target id, kind, yaw_rad, d_m and the sim-time window start_s..end_s in which
// it is active) for the tools that evaluate the session. Shuts down at end_s of sim time,
// so that a launch with required="true" on this node ends with the session.
// Evaluation-only input: with hand_source "truth" the truth stands in for the hand tracking.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <Eigen/Geometry>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include "hwall/HapticTarget.h"
#include "hwall/SimTruth.h"
#include "hwall/UserState.h"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/scripted_targets.hpp"

namespace {

constexpr const char* kBaseFrame = "iiwa_link_0";

class TargetSourceNode {
 public:
  TargetSourceNode(ros::NodeHandle& nh, hwall::sim::Session session, const hwall::sim::Scenario& scenario,
                   double rate_hz, double velocity_window_s, bool hand_from_user)
      : source_(std::move(session), scenario),
        period_s_(1.0 / rate_hz),
        velocity_(velocity_window_s),
        hand_from_user_(hand_from_user) {
    msg_.header.frame_id = kBaseFrame;
    target_pub_ = nh.advertise<hwall::HapticTarget>("/hwall/target", 10);
    truth_sub_ = nh.subscribe("/hwall/sim/truth", 100, &TargetSourceNode::onTruth, this,
                              ros::TransportHints().tcpNoDelay());
    if (hand_from_user_)
      user_sub_ = nh.subscribe("/hwall/user", 10, &TargetSourceNode::onUser, this, ros::TransportHints().tcpNoDelay());
    end_timer_ = nh.createTimer(ros::Duration(0.05), &TargetSourceNode::onEndCheck, this);
    silence_timer_ = nh.createWallTimer(ros::WallDuration(10.0), &TargetSourceNode::onSilence, this, /*oneshot=*/true);
  }

 private:
  // The tracked palm (base frame); confidence 0 keeps the last one, at rest.
  void onUser(const hwall::UserState::ConstPtr& msg) {
    if (msg->header.frame_id != kBaseFrame) {
      ROS_ERROR_THROTTLE(5.0, "hwall_target_source_node: /hwall/user is in frame '%s', not the robot base '%s'; "
                         "ignoring it (the tracker publishes it in the base frame)",
                         msg->header.frame_id.c_str(), kBaseFrame);
      return;
    }
    const Eigen::Vector3d p(msg->palm_m.x, msg->palm_m.y, msg->palm_m.z);
    const Eigen::Vector3d v(msg->palm_velocity_mps.x, msg->palm_velocity_mps.y, msg->palm_velocity_mps.z);
    if (msg->confidence > 0.0f && p.allFinite() && v.allFinite()) {
      p_user_palm_ = p;
      v_user_palm_ = v;
      have_user_palm_ = true;
    } else {
      v_user_palm_.setZero();
    }
  }

  void onTruth(const hwall::SimTruth::ConstPtr& msg) {
    if (msg->header.frame_id != kBaseFrame) {
      ROS_ERROR_ONCE("hwall_target_source_node: /hwall/sim/truth is in frame '%s', not the robot base '%s'; "
                     "ignoring it (run the hwall simulator)",
                     msg->header.frame_id.c_str(), kBaseFrame);
      return;
    }
    ++truth_count_;
    hwall::sim::UserObservation user;
    user.t_s = msg->header.stamp.toSec();
    // The head frame's x axis is the gaze.
    const geometry_msgs::Pose& head = msg->head;
    user.p_BaseHead_m = Eigen::Vector3d(head.position.x, head.position.y, head.position.z);
    if (!hand_from_user_) {
      user.p_BasePalm_m = Eigen::Vector3d(msg->palm.position.x, msg->palm.position.y, msg->palm.position.z);
      user.v_BasePalm_mps = velocity_.update(user.t_s, user.p_BasePalm_m);
    } else if (have_user_palm_) {
      user.p_BasePalm_m = p_user_palm_;
      user.v_BasePalm_mps = v_user_palm_;
    } else {
      user.p_BasePalm_m = user.p_BaseHead_m;  // no palm yet: at rest at the head
      user.v_BasePalm_mps.setZero();
    }
    const Eigen::Quaterniond q_BaseHead(head.orientation.w, head.orientation.x, head.orientation.y, head.orientation.z);
    user.gaze_Base = q_BaseHead.norm() > 0.5 ? Eigen::Vector3d(q_BaseHead.normalized() * Eigen::Vector3d::UnitX())
                                             : Eigen::Vector3d::Zero();
    const hwall::control::HapticTarget& target = source_.update(user);
    const bool changed = target.kind != last_kind_ || target.target_id != last_id_;
    if (!changed && user.t_s < next_publish_s_) return;
    next_publish_s_ = std::max(next_publish_s_ + period_s_, user.t_s);
    if (changed) {
      last_kind_ = target.kind;
      last_id_ = target.target_id;
      if (target.kind == hwall::control::TargetKind::kNone) {
        ROS_INFO("hwall_target_source_node: t = %.3f s: no target", user.t_s);
      } else {
        ROS_INFO("hwall_target_source_node: t = %.3f s: target %u (%s), contact (%.3f, %.3f, %.3f) m", user.t_s,
                 target.target_id, target.kind == hwall::control::TargetKind::kDoor ? "door" : "wall",
                 target.p_BaseContact_m.x(), target.p_BaseContact_m.y(), target.p_BaseContact_m.z());
      }
    }
    publish(target, msg->header.stamp);
  }

  void publish(const hwall::control::HapticTarget& target, const ros::Time& stamp) {
    msg_.header.stamp = stamp;
    msg_.kind = static_cast<std::uint8_t>(target.kind);
    msg_.target_id = target.target_id;
    msg_.wall_yaw_rad = target.wall_yaw_rad;
    msg_.sample_index = target.sample_index;
    msg_.contact_point_m.x = target.p_BaseContact_m.x();
    msg_.contact_point_m.y = target.p_BaseContact_m.y();
    msg_.contact_point_m.z = target.p_BaseContact_m.z();
    msg_.hinge_point_m.x = target.p_BaseHinge_m.x();
    msg_.hinge_point_m.y = target.p_BaseHinge_m.y();
    msg_.hinge_point_m.z = target.p_BaseHinge_m.z();
    msg_.door_width_m = target.door_width_m;
    msg_.door_stiffness_n_per_m = target.door_stiffness_N_per_m;
    msg_.door_damping_n_s_per_m = target.door_damping_Ns_per_m;
    target_pub_.publish(msg_);
  }

  void onEndCheck(const ros::TimerEvent&) {
    if (ros::Time::now().toSec() < source_.sessionDuration_s()) return;
    ROS_INFO("hwall_target_source_node: session '%s' over at t = %.3f s (%d truth messages); shutting down",
             source_.session().name.c_str(), ros::Time::now().toSec(), truth_count_);
    ros::shutdown();
  }

  void onSilence(const ros::WallTimerEvent&) {
    if (truth_count_ == 0) {
      ROS_WARN("hwall_target_source_node: no /hwall/sim/truth after 10 s: is the simulator running with the "
               "same session (~session_path)?");
    }
  }

  hwall::sim::ScriptedTargetSource source_;
  double period_s_;
  hwall::sim::FiniteDifferenceVelocity velocity_;
  double next_publish_s_ = 0.0;
  hwall::control::TargetKind last_kind_ = hwall::control::TargetKind::kNone;
  std::uint32_t last_id_ = 0;
  int truth_count_ = 0;
  bool hand_from_user_ = true;
  bool have_user_palm_ = false;
  Eigen::Vector3d p_user_palm_ = Eigen::Vector3d::Zero(), v_user_palm_ = Eigen::Vector3d::Zero();
  hwall::HapticTarget msg_;
  ros::Publisher target_pub_;
  ros::Subscriber truth_sub_, user_sub_;
  ros::Timer end_timer_;
  ros::WallTimer silence_timer_;
};

// The session on the parameter server, for the tools that evaluate it.
void publishSessionParams(ros::NodeHandle& nh, const hwall::sim::Session& session,
                          const hwall::sim::Scenario& scenario) {
  nh.setParam("/hwall/session/name", session.name);
  nh.setParam("/hwall/session/scenario_path", session.scenario_path);
  nh.setParam("/hwall/session/duration_s", scenario.duration_s());
  nh.setParam("/hwall/session/end_s", scenario.duration_s() + session.end_margin_s);
  XmlRpc::XmlRpcValue targets;
  targets.setSize(static_cast<int>(session.targets.size()));
  for (std::size_t i = 0; i < session.targets.size(); ++i) {
    const hwall::sim::SessionTarget& t = session.targets[i];
    const hwall::sim::UserAction& first = scenario.actions[static_cast<std::size_t>(t.actions.front())];
    const hwall::sim::UserAction& last = scenario.actions[static_cast<std::size_t>(t.actions.back())];
    XmlRpc::XmlRpcValue& entry = targets[static_cast<int>(i)];
    entry["id"] = static_cast<int>(t.id);
    entry["kind"] = std::string(t.kind == hwall::sim::SessionTarget::Kind::kDoor ? "door" : "wall");
    entry["yaw_rad"] = t.yaw_rad;
    entry["d_m"] = t.d_m;
    entry["start_s"] = first.start_s;
    entry["end_s"] = last.start_s + last.duration_s;
  }
  nh.setParam("/hwall/session/targets", targets);
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "hwall_target_source_node");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::string session_path;
  if (!pnh.getParam("session_path", session_path) || session_path.empty()) {
    ROS_FATAL("hwall_target_source_node: parameter ~session_path is not set; give a session file "
              "(e.g. _session_path:=$(rospack find hwall)/sessions/demo.yaml)");
    return EXIT_FAILURE;
  }
  const double rate_hz = pnh.param("rate_hz", 100.0);
  const double velocity_window_s = pnh.param("velocity_window_s", 0.02);
  const std::string hand_source = pnh.param<std::string>("hand_source", "user");
  if (hand_source != "user" && hand_source != "truth") {
    ROS_FATAL("hwall_target_source_node: ~hand_source must be \"user\" (/hwall/user, the tracker's) or \"truth\" "
              "(/hwall/sim/truth), got \"%s\"",
              hand_source.c_str());
    return EXIT_FAILURE;
  }
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0) || !(std::isfinite(velocity_window_s) && velocity_window_s > 0.0)) {
    ROS_FATAL("hwall_target_source_node: ~rate_hz and ~velocity_window_s must be > 0 (100 Hz, 0.02 s), got %g and %g",
              rate_hz, velocity_window_s);
    return EXIT_FAILURE;
  }

  std::unique_ptr<TargetSourceNode> node;
  try {
    hwall::sim::Session session = hwall::sim::parseSessionFile(session_path);
    const hwall::sim::Scenario scenario = hwall::sim::parseScenarioFile(session.scenario_path);
    publishSessionParams(nh, session, scenario);
    ROS_INFO("hwall_target_source_node: session '%s' (%s): %zu targets over %.2f s of scenario %s",
             session.name.c_str(), session_path.c_str(), session.targets.size(), scenario.duration_s(),
             session.scenario_path.c_str());
    node = std::make_unique<TargetSourceNode>(nh, std::move(session), scenario, rate_hz, velocity_window_s,
                                              hand_source == "user");
    ROS_INFO("hwall_target_source_node: the palm from %s", hand_source == "user" ? "/hwall/user" : "/hwall/sim/truth");
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_target_source_node: %s", error.what());
    return EXIT_FAILURE;
  }
  ros::spin();
  return EXIT_SUCCESS;
}
