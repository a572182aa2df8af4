// Geometry of a map's stored lines in the base frame, for viewers and plots.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "hwall/map/map_data.hpp"

namespace hwall::map {

// Unit board normal n and in-plane horizontal t of a yaw sample, base frame
// (docs/architecture.md: n = (cos g, sin g, 0), t = (-sin g, cos g, 0)).
Eigen::Vector3d boardNormal(double yaw_rad);
Eigen::Vector3d planeHorizontal(double yaw_rad);

// The point of plane coordinates (d, s, z) on orientation yaw, base frame.
Eigen::Vector3d planePoint(double yaw_rad, double d_m, double s_m, double z_m);

// One stored interval of one node, as a segment in the base frame.
struct NodeSegment {
  std::int32_t d_index = 0;
  std::int32_t z_index = 0;
  Eigen::Vector3d p_BaseStart = Eigen::Vector3d::Zero();  // at s = interval lo
  Eigen::Vector3d p_BaseEnd = Eigen::Vector3d::Zero();    // at s = interval hi
};

// Every stored interval of orientation sample `sample_index`, in node order.
// Throws std::out_of_range if the sample index is not in the map.
std::vector<NodeSegment> nodeSegments(const MapData& map, std::size_t sample_index);

}  // namespace hwall::map
