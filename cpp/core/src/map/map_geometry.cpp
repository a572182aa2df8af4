#include "hwall/map/map_geometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hwall::map {

Eigen::Vector3d boardNormal(double yaw_rad) {
  return {std::cos(yaw_rad), std::sin(yaw_rad), 0.0};
}

Eigen::Vector3d planeHorizontal(double yaw_rad) {
  return {-std::sin(yaw_rad), std::cos(yaw_rad), 0.0};
}

Eigen::Vector3d planePoint(double yaw_rad, double d_m, double s_m, double z_m) {
  return d_m * boardNormal(yaw_rad) + s_m * planeHorizontal(yaw_rad) + Eigen::Vector3d(0, 0, z_m);
}

std::vector<NodeSegment> nodeSegments(const MapData& map, std::size_t sample_index) {
  if (sample_index >= map.orientation_count()) {
    throw std::out_of_range("orientation sample " + std::to_string(sample_index) +
                            " is not in the map, which has " +
                            std::to_string(map.orientation_count()) + " samples");
  }
  const double yaw_rad = map.yaw_samples_rad[sample_index];
  std::vector<NodeSegment> segments;
  for (std::int32_t j = 0; j < map.d_grid.count; ++j) {
    for (std::int32_t k = 0; k < map.z_grid.count; ++k) {
      const std::size_t node = map.node_index(sample_index, j, k);
      const double d_m = map.d_grid.node(j);
      const double z_m = map.z_grid.node(k);
      for (std::uint32_t m = map.node_begin[node]; m < map.node_begin[node + 1]; ++m) {
        NodeSegment segment;
        segment.d_index = j;
        segment.z_index = k;
        segment.p_BaseStart = planePoint(yaw_rad, d_m, map.intervals_m[2 * m], z_m);
        segment.p_BaseEnd = planePoint(yaw_rad, d_m, map.intervals_m[2 * m + 1], z_m);
        segments.push_back(segment);
      }
    }
  }
  return segments;
}

}  // namespace hwall::map
