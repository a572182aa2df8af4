// The collision settings a node expects of its map (decision 46), read from the node's own
// parameters: the one place that names them, for the controller and the map node alike.
#pragma once

#include <ros/node_handle.h>

#include <stdexcept>
#include <string>

#include "hwall/map/map_data.hpp"
#include "hwall/map/map_identity.hpp"
#include "node_params.hpp"

namespace hwall::nodes {

inline constexpr const char* kMapCollisionMarginParam = "map_collision_margin_m";  // m, default 0.01
inline constexpr const char* kMapKeepOutFileParam = "map_keep_out_file";          // YAML path, default none

// 0 .. 0.1 m: a clearance is a distance >= 0, and one beyond 10 cm (ten times the builder's
// default) is a unit mistake (mm or cm given as m) rather than a map anyone built.
inline constexpr RangeCheck kMapCollisionMarginRange{
    kMapCollisionMarginParam, 0.0, 0.1, "m",
    "the clearance the map was built with, its build.collision.margin_m; the builder's default is 0.01"};

// Throws std::runtime_error naming the parameter and its range if ~map_collision_margin_m is
// not a number in 0 .. 0.1 m, and naming the files and the fix if the map was built with
// other collision settings than ~map_collision_margin_m and ~map_keep_out_file say (or none).
inline void requireMapMatchesCollisionParams(const ros::NodeHandle& pnh, const hwall::map::MapData& map,
                                             const std::string& map_path) {
  hwall::map::MapCollisionSettings expected;
  std::string errors;
  readInRange(pnh, kMapCollisionMarginRange, expected.margin_m, errors);
  if (!errors.empty()) throw std::runtime_error("bad parameter:\n" + errors);
  pnh.param(kMapKeepOutFileParam, expected.keep_out_path, expected.keep_out_path);
  hwall::map::requireMapMatchesCollision(map, map_path, expected);
}

}  // namespace hwall::nodes
