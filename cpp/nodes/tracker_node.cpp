// hwall_tracker_node: the user's head and reaching palm from the depth camera
// (hwall::tracking::Tracker, docs/tracking.md), published as /hwall/user at the camera's rate.
//   ~urdf_path (string, required)      the rig's URDF: its collision shapes are the self-filter
//   ~base_frame (string, iiwa_link_0)  frame of /hwall/user and of the user volume
//   ~publish_user_points (bool, false) the segmented user cloud on ~user_points (RViz)
//   ~joint_buffer_s (double, 0.5)      joint states kept to pick the one nearest a cloud's stamp
//   the tracker's parameters (hwall::tracking::trackerFields: names, ranges, units;
//   launch_ros1/config/tracker.yaml); a bad or unknown one stops the node naming it.
// Subscribes /camera/depth/points (sensor_msgs/PointCloud2, organised, x y z float32 in the
// optical frame) and /iiwa/joint_states; the camera's pose from tf (base_frame <- the cloud's
// frame, latest: the camera is fixed). Publishes /hwall/user (hwall/UserState, base_frame,
// stamped with the publish time the positions are predicted to) for every cloud, with
// confidence 0 and the last positions held when the frame gave nothing (the reason logged,
// throttled). The node only wires topics, tf and parameters: the algorithm is hwall_tracking.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "hwall/UserState.h"
#include "hwall/model/robot_model.hpp"
#include "hwall/tracking/tracker.hpp"
#include "node_params.hpp"
#include "pose_msg.hpp"
#include "unknown_params.hpp"

namespace {

namespace tr = hwall::tracking;

struct JointSample {
  double t_s;
  Eigen::VectorXd q_rad;
};

// Where x, y, z are in a PointCloud2's points (float32, consecutive), or an explanation.
bool xyzLayout(const sensor_msgs::PointCloud2& msg, std::string& why) {
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const auto it = std::find_if(msg.fields.begin(), msg.fields.end(),
                                 [&](const sensor_msgs::PointField& f) { return f.name == names[k]; });
    if (it == msg.fields.end() || it->datatype != sensor_msgs::PointField::FLOAT32 ||
        it->offset != static_cast<std::uint32_t>(4 * k)) {
      why = std::string("the cloud's field '") + names[k] + "' is missing or not float32 at offset " + std::to_string(4 * k) +
            " (the tracker reads x, y, z float32 at the start of each point)";
      return false;
    }
  }
  if (msg.is_bigendian) {
    why = "the cloud is big-endian";
    return false;
  }
  return true;
}

class TrackerNode {
 public:
  TrackerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, tr::Tracker tracker, std::vector<std::string> joint_names,
              std::string base_frame, bool publish_points, double joint_buffer_s)
      : tracker_(std::move(tracker)),
        joint_names_(std::move(joint_names)),
        base_frame_(std::move(base_frame)),
        joint_buffer_s_(joint_buffer_s),
        tf_listener_(tf_buffer_) {
    user_pub_ = nh.advertise<hwall::UserState>("/hwall/user", 10);
    if (publish_points) points_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("user_points", 2);
    // The joint states on their own queue and thread: a cloud takes tens of ms to process, and
    // on the main queue the joint states of its stamp would wait behind it (the nearest one in
    // the buffer was then 70 to 120 ms old: stale_joints in the rostest).
    joint_nh_.setCallbackQueue(&joint_queue_);
    joint_sub_ = joint_nh_.subscribe("/iiwa/joint_states", 200, &TrackerNode::onJoints, this, ros::TransportHints().tcpNoDelay());
    joint_spinner_.start();
    cloud_sub_ = nh.subscribe("/camera/depth/points", 2, &TrackerNode::onCloud, this, ros::TransportHints().tcpNoDelay());
  }

 private:
  void onJoints(const sensor_msgs::JointState::ConstPtr& msg) {
    const std::lock_guard<std::mutex> lock(joints_mutex_);
    if (index_.empty()) {
      for (const std::string& name : joint_names_) {
        const auto it = std::find(msg->name.begin(), msg->name.end(), name);
        if (it == msg->name.end()) {
          ROS_ERROR_THROTTLE(5.0, "hwall_tracker_node: /iiwa/joint_states has no joint '%s' (the URDF's); ignoring it",
                             name.c_str());
          return;
        }
        index_.push_back(static_cast<int>(it - msg->name.begin()));
      }
    }
    JointSample s{msg->header.stamp.toSec(), Eigen::VectorXd(static_cast<Eigen::Index>(joint_names_.size()))};
    for (std::size_t j = 0; j < index_.size(); ++j) {
      const std::size_t i = static_cast<std::size_t>(index_[j]);
      s.q_rad[static_cast<Eigen::Index>(j)] = i < msg->position.size() ? msg->position[i] : NAN;
    }
    joints_.push_back(std::move(s));
    while (!joints_.empty() && joints_.back().t_s - joints_.front().t_s > joint_buffer_s_) joints_.pop_front();
  }

  void onCloud(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    tr::TrackerInput in;
    in.cloud.data = msg->data.data();
    in.cloud.size_bytes = msg->data.size();
    in.cloud.width = static_cast<int>(msg->width);
    in.cloud.height = static_cast<int>(msg->height);
    in.cloud.point_step_bytes = msg->point_step;
    in.cloud.frame_id = msg->header.frame_id;
    in.cloud.stamp_s = msg->header.stamp.toSec();
    in.publish_time_s = ros::Time::now().toSec();
    std::string why;
    if (!xyzLayout(*msg, why)) {
      in.cloud.data = nullptr;  // the tracker reports it as an empty cloud; say why here
      ROS_ERROR_THROTTLE(5.0, "hwall_tracker_node: %s", why.c_str());
    }
    // The joint state nearest the cloud's stamp (the tracker judges its age).
    std::unique_lock<std::mutex> lock(joints_mutex_);
    if (!joints_.empty()) {
      const auto nearest = std::min_element(joints_.begin(), joints_.end(), [&](const JointSample& a, const JointSample& b) {
        return std::abs(a.t_s - in.cloud.stamp_s) < std::abs(b.t_s - in.cloud.stamp_s);
      });
      in.q_rad = nearest->q_rad;
      in.joints_stamp_s = nearest->t_s;
    } else {
      in.q_rad = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(joint_names_.size()), 0.0);
      in.joints_stamp_s = -1e9;  // stale: no joint state yet
    }
    lock.unlock();
    bool have_tf = true;
    try {
      const geometry_msgs::TransformStamped tf = tf_buffer_.lookupTransform(base_frame_, msg->header.frame_id, ros::Time(0));
      const auto& r = tf.transform.rotation;
      const auto& t = tf.transform.translation;
      in.X_BaseCamera = Eigen::Isometry3d::Identity();
      in.X_BaseCamera.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
      in.X_BaseCamera.translation() = Eigen::Vector3d(t.x, t.y, t.z);
    } catch (const tf2::TransformException& e) {
      have_tf = false;
      why = std::string("no tf from ") + base_frame_ + " to the cloud's frame '" + msg->header.frame_id + "': " + e.what() +
            " (is the camera's static transform published?)";
    }
    const tr::TrackerOutput* out = nullptr;
    if (have_tf) {
      out = &tracker_.update(in);
    } else {
      // No camera pose: nothing can be placed in the base frame. Publish the held state, confidence 0.
      held_ = tracker_.output();
      held_.confidence = 0.0;
      held_.v_BasePalm_mps.setZero();
      held_.v_BaseHead_mps.setZero();
      held_.diagnostic = why;
      held_.stamp_s = in.publish_time_s;
      out = &held_;
    }
    if (out->confidence == 0.0 && (out->diagnostic != last_diagnostic_ || !have_tf))
      ROS_WARN_THROTTLE(1.0, "hwall_tracker_node: %s: %s", have_tf ? tr::toString(out->result) : "no_tf",
                        out->diagnostic.c_str());
    last_diagnostic_ = out->diagnostic;
    publish(*out, msg->header.stamp);
    if (points_pub_ && have_tf) publishPoints(msg->header.stamp);
  }

  void publish(const tr::TrackerOutput& out, const ros::Time& cloud_stamp) {
    hwall::UserState u;
    u.header.frame_id = base_frame_;
    u.header.stamp = out.stamp_s > 0.0 ? ros::Time(out.stamp_s) : cloud_stamp;
    hwall::nodes::toXyzMsg(out.p_BaseHead_m, u.head_m);
    hwall::nodes::toXyzMsg(out.p_BasePalm_m, u.palm_m);
    hwall::nodes::toXyzMsg(out.v_BasePalm_mps, u.palm_velocity_mps);
    hwall::nodes::toXyzMsg(out.n_BasePalm, u.palm_normal);
    u.confidence = static_cast<float>(out.confidence);
    user_pub_.publish(u);
  }

  void publishPoints(const ros::Time& stamp) {
    const tr::Cloud& c = tracker_.userCloud();
    sensor_msgs::PointCloud2 m;
    m.header.frame_id = base_frame_;
    m.header.stamp = stamp;
    m.height = 1;
    m.width = static_cast<std::uint32_t>(c.size());
    for (const char* name : {"x", "y", "z"}) {
      sensor_msgs::PointField f;
      f.name = name;
      f.offset = static_cast<std::uint32_t>(4 * m.fields.size());
      f.datatype = sensor_msgs::PointField::FLOAT32;
      f.count = 1;
      m.fields.push_back(f);
    }
    m.point_step = 12;
    m.row_step = 12 * m.width;
    m.is_dense = true;
    m.data.resize(m.row_step);
    for (std::size_t i = 0; i < c.size(); ++i) std::memcpy(&m.data[12 * i], c.points[i].data, 12);
    points_pub_.publish(m);
  }

  tr::Tracker tracker_;
  std::vector<std::string> joint_names_;
  std::string base_frame_;
  double joint_buffer_s_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::NodeHandle joint_nh_;
  ros::CallbackQueue joint_queue_;
  ros::AsyncSpinner joint_spinner_{1, &joint_queue_};
  std::mutex joints_mutex_;
  std::vector<int> index_;
  std::deque<JointSample> joints_;
  tr::TrackerOutput held_;
  std::string last_diagnostic_;
  ros::Publisher user_pub_, points_pub_;
  ros::Subscriber joint_sub_, cloud_sub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "hwall_tracker_node");
  ros::NodeHandle nh, pnh("~");
  std::string urdf_path;
  if (!pnh.getParam("urdf_path", urdf_path) || urdf_path.empty()) {
    ROS_FATAL("hwall_tracker_node: parameter ~urdf_path is not set; give the rig's URDF (description/hwall_rig.urdf)");
    return EXIT_FAILURE;
  }
  const std::string base_frame = pnh.param<std::string>("base_frame", hwall::model::RobotModel::kDefaultBaseFrame);
  const bool publish_points = pnh.param("publish_user_points", false);
  tr::TrackerParams params;
  std::string errors;
  std::vector<std::string> known{"urdf_path", "base_frame", "publish_user_points", "joint_buffer_s", "camera_frame"};
  double joint_buffer_s = 0.5;
  hwall::nodes::readInRange(pnh, {"joint_buffer_s", 0.05, 10.0, "s", "joint states kept for the nearest-stamp pick"},
                            joint_buffer_s, errors);
  params.camera_frame = pnh.param<std::string>("camera_frame", params.camera_frame);
  for (const tr::TrackerField& f : tr::trackerFields(params)) {
    known.emplace_back(f.name);
    if (f.value_d) {
      hwall::nodes::readInRange(pnh, {f.name, f.min, f.max, f.unit, f.meaning}, *f.value_d, errors);
    } else if (pnh.hasParam(f.name)) {
      int v = 0;
      if (!pnh.getParam(f.name, v)) {
        errors += std::string("  ~") + f.name + " must be an integer (" + f.unit + ")\n";
      } else {
        *f.value_i = v;
      }
    }
  }
  for (const std::string& line : tr::validateTrackerParams(params)) errors += "  " + line + "\n";
  for (const std::string& key : hwall::nodes::unknownPrivateParams(pnh, known))
    errors += "  ~" + key + " is not a parameter of hwall_tracker_node (misspelt? see launch_ros1/config/tracker.yaml)\n";
  if (!errors.empty()) {
    ROS_FATAL("hwall_tracker_node: bad parameters (see docs/tracking.md and launch_ros1/config/tracker.yaml):\n%s",
              errors.c_str());
    return EXIT_FAILURE;
  }
  try {
    const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(urdf_path, base_frame);
    tr::Tracker tracker(params, tr::RobotShapes::fromUrdfFile(urdf_path, model.jointNames(), base_frame));
    const std::size_t shapes = tracker.robot().shapes().size();
    TrackerNode node(nh, pnh, std::move(tracker), model.jointNames(), base_frame, publish_points, joint_buffer_s);
    ROS_INFO("hwall_tracker_node: %s, %zu collision shapes, user volume x %.2f..%.2f y %.2f..%.2f z %.2f..%.2f m (%s)",
             urdf_path.c_str(), shapes, params.volume_min_x_m, params.volume_max_x_m,
             params.volume_min_y_m, params.volume_max_y_m, params.volume_min_z_m, params.volume_max_z_m, base_frame.c_str());
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("hwall_tracker_node: %s", e.what());
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}
