// hwall_map_node: serves a reachability map to ROS.
//   ~map_path (string, required)   the .hwmap file
//   ~urdf_path (string, required)  the rig's URDF: the map's robot.urdf_sha256 must be its
//                                  SHA-256 or the node refuses to start (a map of another
//                                  robot or tool answers "reachable" where this arm is not)
//   ~margin_m (double, optional; 0 .. 0.05 m)  s-margin of the conservative lookup; default:
//                                  the map's own
//   ~marker_sample (int, optional; 0 .. samples - 1) orientation sample drawn on
//                                  /hwall/markers; default: the middle one
// Any other key under ~ stops the node (a typo would keep a default without a word).
// Service ~query (hwall/QueryReachability); latched /hwall/markers (visualization_msgs/MarkerArray).
// The node only wires parameters and topics: reading, validation and lookup live in hwall_core.
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <geometry_msgs/Point.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>

#include "hwall/QueryReachability.h"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_geometry.hpp"
#include "hwall/map/map_identity.hpp"
#include "hwall/map/map_lookup.hpp"
#include "map_collision_params.hpp"
#include "node_params.hpp"
#include "unknown_params.hpp"

namespace {

geometry_msgs::Point toPoint(const Eigen::Vector3d& p) {
  geometry_msgs::Point msg;
  msg.x = p.x();
  msg.y = p.y();
  msg.z = p.z();
  return msg;
}

visualization_msgs::MarkerArray mapMarkers(const hwall::map::MapData& map, std::size_t sample) {
  visualization_msgs::Marker lines;
  lines.header.frame_id = map.robot.base_frame;
  lines.header.stamp = ros::Time(0);
  lines.ns = "hwall_map";
  lines.id = static_cast<int>(sample);
  lines.type = visualization_msgs::Marker::LINE_LIST;
  lines.action = visualization_msgs::Marker::ADD;
  lines.pose.orientation.w = 1.0;
  lines.scale.x = 0.004;  // line width, m
  lines.color.r = 0.1f;
  lines.color.g = 0.7f;
  lines.color.b = 0.3f;
  lines.color.a = 0.8f;
  for (const auto& segment : hwall::map::nodeSegments(map, sample)) {
    lines.points.push_back(toPoint(segment.p_BaseStart));
    lines.points.push_back(toPoint(segment.p_BaseEnd));
  }
  visualization_msgs::MarkerArray markers;
  markers.markers.push_back(lines);
  return markers;
}

class MapNode {
 public:
  MapNode(const hwall::map::MapData& map, double margin_m)
      : lookup_(map), margin_m_(margin_m) {}

  bool query(hwall::QueryReachability::Request& request,
             hwall::QueryReachability::Response& response) {  // roscpp wants non-const
    const Eigen::Vector3d p_BasePanel(request.point_m.x, request.point_m.y, request.point_m.z);
    const hwall::map::LookupResult result = lookup_.lookup(request.wall_yaw_rad, p_BasePanel, margin_m_);
    response.status = static_cast<std::uint8_t>(result.status);
    response.reachable = result.reachable;
    response.sample_index = result.sample_index;
    response.sample_yaw_rad = result.sample_yaw_rad;
    response.redirection_rad = result.redirection_rad;
    response.d_m = result.d_m;
    response.s_m = result.s_m;
    response.z_m = result.z_m;
    response.boundary_distance_m = result.boundary_distance_m;
    return true;
  }

 private:
  hwall::map::ReachabilityLookup lookup_;
  double margin_m_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "hwall_map_node");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::string map_path;
  if (!pnh.getParam("map_path", map_path) || map_path.empty()) {
    ROS_FATAL("hwall_map_node: parameter ~map_path is not set; give the .hwmap file to serve "
              "(e.g. _map_path:=maps/<name>.hwmap)");
    return EXIT_FAILURE;
  }
  std::string urdf_path;
  if (!pnh.getParam("urdf_path", urdf_path) || urdf_path.empty()) {
    ROS_FATAL("hwall_map_node: parameter ~urdf_path is not set; give the URDF of the robot the map is for "
              "(e.g. _urdf_path:=$(rospack find hwall)/description/hwall_rig.urdf): the map's "
              "robot.urdf_sha256 must be its SHA-256");
    return EXIT_FAILURE;
  }
  const std::vector<std::string> unknown =
      hwall::nodes::unknownPrivateParams(pnh, {"map_path", "urdf_path", "margin_m", "marker_sample", hwall::nodes::kMapCollisionMarginParam, hwall::nodes::kMapKeepOutFileParam});
  if (!unknown.empty()) {
    std::string keys;
    for (const std::string& key : unknown) keys += "  ~" + key + "\n";
    ROS_FATAL("hwall_map_node: parameters that are not this node's (a typo? see launch_ros1/config/map_server.yaml):\n%s",
              keys.c_str());
    return EXIT_FAILURE;
  }
  hwall::map::MapData map;
  try {
    map = hwall::map::readMapFile(map_path);
    hwall::map::requireMapMatchesUrdf(map, map_path, urdf_path);
    hwall::nodes::requireMapMatchesCollisionParams(pnh, map, map_path);
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_map_node: %s", error.what());
    return EXIT_FAILURE;
  }
  // 0 .. 0.05 m: a margin beyond one grid spacing of the shipped maps (50 mm) removes whole
  // cells of the map rather than guarding its interval ends (the map's own default: 2 mm).
  constexpr hwall::nodes::RangeCheck kMargin{"margin_m", 0.0, 0.05, "m", "default: the map's margins.lookup_margin_m"};
  double margin_m = map.lookup_margin_m;
  std::string param_errors;
  hwall::nodes::readInRange(pnh, kMargin, margin_m, param_errors);
  if (!param_errors.empty()) {
    ROS_FATAL("hwall_map_node: bad parameters:\n%s", param_errors.c_str());
    return EXIT_FAILURE;
  }
  const int default_sample = static_cast<int>(map.orientation_count() / 2);
  const int marker_sample = pnh.param("marker_sample", default_sample);
  if (marker_sample < 0 || static_cast<std::size_t>(marker_sample) >= map.orientation_count()) {
    ROS_FATAL("hwall_map_node: ~marker_sample %d is not a sample of the map (0..%zu)", marker_sample,
              map.orientation_count() - 1);
    return EXIT_FAILURE;
  }

  std::unique_ptr<MapNode> node;
  try {
    node = std::make_unique<MapNode>(map, margin_m);
  } catch (const std::exception& error) {
    ROS_FATAL("hwall_map_node: %s", error.what());
    return EXIT_FAILURE;
  }
  ros::ServiceServer server = pnh.advertiseService("query", &MapNode::query, node.get());
  ros::Publisher markers = nh.advertise<visualization_msgs::MarkerArray>("/hwall/markers", 1, true);
  markers.publish(mapMarkers(map, static_cast<std::size_t>(marker_sample)));
  ROS_INFO("hwall_map_node: serving %s (%zu orientations, %d x %d nodes, margin %.4f m)",
           map_path.c_str(), map.orientation_count(), map.d_grid.count, map.z_grid.count, margin_m);
  ros::spin();
  return EXIT_SUCCESS;
}
