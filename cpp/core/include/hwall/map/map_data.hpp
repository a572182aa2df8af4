// In-memory contents of a per-plane reachability map (.hwmap), as read from a file
// or built in code. Plain data: no behaviour beyond index arithmetic. The file reader
// (map_file.hpp) produces it, the lookup (map_lookup.hpp) consumes it.
//
// Geometry (docs/architecture.md, docs/map_format.md): orientation sample i has yaw
// gamma_i; board normal n_i = (cos g, sin g, 0) and in-plane horizontal
// t_i = (-sin g, cos g, 0), both in the base frame. Plane P(i, d) = {p : n_i . p = d};
// on it a point has coordinates s = t_i . p and z = p.z. Node (i, j, k) is the line
// d = d_grid.node(j), z = z_grid.node(k) on orientation i; it stores the sorted,
// disjoint intervals of s where the panel centre can be placed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hwall::map {

// A uniform 1-D grid: node k is at origin_m + k * spacing_m, k = 0 .. count-1.
struct Grid1D {
  double origin_m = 0.0;
  double spacing_m = 0.0;
  std::int32_t count = 0;

  double node(std::int32_t k) const { return origin_m + spacing_m * static_cast<double>(k); }
  double last() const { return node(count - 1); }
};

struct RobotIdentity {
  std::string robot_name;   // e.g. "kuka_lbr_iiwa_7_r800"
  std::string tool_name;    // e.g. "hwall_board_400x300x5"
  std::string urdf_sha256;  // hex SHA-256 of the URDF text the map was built from
  std::string base_frame;   // frame of the map's coordinates, e.g. "iiwa_link_0"
  std::string panel_frame;  // frame whose origin the intervals locate, e.g. "panel"
};

// Optional finer lines inside some cells (format version 2, docs/map_format.md
// "Refinement"). Cell (i, j, k), j < d_grid.count - 1, k < z_grid.count - 1, has index
// MapData::cell_index(i, j, k). A refined cell is cut into r x r sub-cells, r = subdivisions;
// its sub-node (a, b), a, b = 0 .. r, is the line d = d_grid.node(j) + a h_d / r,
// z = z_grid.node(k) + b h_z / r. The four corners (a, b in {0, r}) are the map's own nodes
// and are not stored again; the other (r + 1)^2 - 4 sub-lines are, in order of
// a (r + 1) + b with the corners skipped (subLineSlot). Their intervals follow the same
// rules as a node's (sorted, strictly separated, in CSR form).
struct MapRefinement {
  std::int32_t subdivisions = 0;           // r, 2 .. kMaxSubdivisions; 0: no refinement
  std::vector<std::uint32_t> cells;        // refined cells' indices, strictly increasing
  std::vector<std::uint32_t> line_begin;   // size cells.size() * linesPerCell() + 1 (or empty)
  std::vector<double> intervals_m;         // pairs, size 2 * line_begin.back()

  static constexpr std::int32_t kMaxSubdivisions = 16;

  bool empty() const {
    return subdivisions == 0 && cells.empty() && line_begin.empty() && intervals_m.empty();
  }
  std::size_t linesPerCell() const {
    const auto n = static_cast<std::size_t>(subdivisions + 1);
    return subdivisions >= 1 ? n * n - 4 : 0;
  }
  // Slot of sub-node (a, b) among a refined cell's stored lines, -1 for a corner.
  static std::int32_t subLineSlot(std::int32_t a, std::int32_t b, std::int32_t r) {
    const bool a_edge = a == 0 || a == r;
    const bool b_edge = b == 0 || b == r;
    if (a_edge && b_edge) return -1;
    const std::int32_t q = a * (r + 1) + b;
    // corners before q: (0, 0) always, (0, r) when q > r, (r, 0) when q > r (r + 1)
    return q - 1 - (q > r ? 1 : 0) - (q > r * (r + 1) ? 1 : 0);
  }
};

struct MapData {
  std::uint32_t format_version = 0;
  RobotIdentity robot;
  std::vector<double> yaw_samples_rad;  // strictly increasing, each in (-pi, pi]
  Grid1D d_grid;                        // plane distance d, metres
  Grid1D z_grid;                        // height z in the base frame, metres
  bool roll_free = false;               // board roll about its normal free (true) or fixed
  double lookup_margin_m = 0.0;         // recommended s-margin for conservative lookups
  double joint_limit_margin_rad = 0.0;  // margin to the joint limits used when building
  std::string build_settings_json;      // free-form JSON object: builder, seed, solver, ...

  // CSR layout: node (i, j, k) owns intervals [node_begin[n], node_begin[n+1]) with
  // n = node_index(i, j, k); interval m is [intervals_m[2m], intervals_m[2m+1]].
  std::vector<std::uint32_t> node_begin;  // size node_count() + 1, node_begin[0] == 0
  std::vector<double> intervals_m;        // size 2 * node_begin.back()

  MapRefinement refinement;  // empty in format version 1

  std::size_t orientation_count() const { return yaw_samples_rad.size(); }
  std::size_t node_count() const {
    return orientation_count() * static_cast<std::size_t>(d_grid.count) *
           static_cast<std::size_t>(z_grid.count);
  }
  std::size_t node_index(std::size_t i, std::int32_t j, std::int32_t k) const {
    return (i * static_cast<std::size_t>(d_grid.count) + static_cast<std::size_t>(j)) *
               static_cast<std::size_t>(z_grid.count) +
           static_cast<std::size_t>(k);
  }
  // Cells (the squares between four nodes) per orientation: (d count - 1) x (z count - 1).
  std::size_t cell_count() const {
    return orientation_count() * static_cast<std::size_t>(d_grid.count - 1) *
           static_cast<std::size_t>(z_grid.count - 1);
  }
  std::size_t cell_index(std::size_t i, std::int32_t j, std::int32_t k) const {
    return (i * static_cast<std::size_t>(d_grid.count - 1) + static_cast<std::size_t>(j)) *
               static_cast<std::size_t>(z_grid.count - 1) +
           static_cast<std::size_t>(k);
  }
};

}  // namespace hwall::map
