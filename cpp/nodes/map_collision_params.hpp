// The collision settings a node expects of its map (decision 46), read from the node's own
// parameters: the one place that names them, for the controller and the map node alike.
#pragma once

#include <ros/node_handle.h>

#include <string>

#include "hwall/map/map_data.hpp"
#include "hwall/map/map_identity.hpp"

namespace hwall::nodes {

inline constexpr const char* kMapCollisionMarginParam = "map_collision_margin_m";  // m, default 0.01
inline constexpr const char* kMapKeepOutFileParam = "map_keep_out_file";          // YAML path, default none

// Throws std::runtime_error naming the files and the fix if the map was built with other
// collision settings than ~map_collision_margin_m and ~map_keep_out_file say (or none).
inline void requireMapMatchesCollisionParams(const ros::NodeHandle& pnh, const hwall::map::MapData& map,
                                             const std::string& map_path) {
  hwall::map::MapCollisionSettings expected;
  pnh.param(kMapCollisionMarginParam, expected.margin_m, expected.margin_m);
  pnh.param(kMapKeepOutFileParam, expected.keep_out_path, expected.keep_out_path);
  hwall::map::requireMapMatchesCollision(map, map_path, expected);
}

}  // namespace hwall::nodes
