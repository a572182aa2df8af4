// The per-cell claims of ReachabilityLookup: the four-corner rule and the interpolated rule
// (map_lookup.hpp step 5; the safety argument: docs/map_format.md, "The lookup between nodes").
#include "map_lookup_cells.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

namespace hwall::map::detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Interval {
  double lo;
  double hi;
};

bool overlaps(const Interval& a, const Interval& b) { return a.lo <= b.hi && b.lo <= a.hi; }

std::vector<Interval> nodeIntervals(const MapData& map, std::size_t i, std::int32_t j,
                                    std::int32_t k) {
  const std::size_t node = map.node_index(i, j, k);
  std::vector<Interval> out;
  for (std::uint32_t m = map.node_begin[node]; m < map.node_begin[node + 1]; ++m) {
    out.push_back({map.intervals_m[2 * m], map.intervals_m[2 * m + 1]});
  }
  return out;
}

// A piece whose ends do not depend on the point: [lo, hi] everywhere in the cell.
CellPiece constantPiece(double lo, double hi) {
  CellPiece piece;
  piece.lo_const_m = lo;
  piece.lo_bilinear_m = {-kInf, 0.0, 0.0, 0.0};
  piece.hi_const_m = hi;
  piece.hi_bilinear_m = {kInf, 0.0, 0.0, 0.0};
  return piece;
}

// The four-corner rule: one piece [max lo, min hi] per choice of one interval at each corner
// that all overlap, in increasing s (the pairwise intersection, kept apart, not merged).
void appendFourCorner(const std::array<std::vector<Interval>, 4>& corners,
                      std::vector<CellPiece>& out) {
  std::vector<Interval> current = corners[0];
  for (std::size_t c = 1; c < 4; ++c) {
    std::vector<Interval> next;
    std::size_t ia = 0, ib = 0;
    const std::vector<Interval>& other = corners[c];
    while (ia < current.size() && ib < other.size()) {
      const double lo = std::max(current[ia].lo, other[ib].lo);
      const double hi = std::min(current[ia].hi, other[ib].hi);
      if (lo <= hi) next.push_back({lo, hi});
      // The interval that ends first cannot overlap anything further in the other list.
      if (current[ia].hi < other[ib].hi) {
        ++ia;
      } else {
        ++ib;
      }
    }
    current = std::move(next);
  }
  for (const Interval& piece : current) out.push_back(constantPiece(piece.lo, piece.hi));
}

// Corner q of a cell: 0 = (j, k), 1 = (j1, k), 2 = (j, k1), 3 = (j1, k1); bit 0 is the d
// side, bit 1 the z side, which is also the order of the bilinear weights.
struct CellFrame {
  std::size_t i;
  std::int32_t j, j1, k, k1;
  std::int32_t jNode(std::size_t q) const { return (q & 1u) ? j1 : j; }
  std::int32_t kNode(std::size_t q) const { return (q & 2u) ? k1 : k; }
};

// One connected component of the cell's intervals (intervals of different corners joined
// when they overlap), with intervals at all four corners: first[q] .. last[q] index corner
// q's sorted list (a component's intervals at one corner are consecutive).
struct Component {
  std::array<std::size_t, 4> first{};
  std::array<std::size_t, 4> last{};
};

std::vector<Component> spanningComponents(const std::array<std::vector<Interval>, 4>& corners) {
  std::vector<std::size_t> offset(5, 0);
  for (std::size_t q = 0; q < 4; ++q) offset[q + 1] = offset[q] + corners[q].size();
  const std::size_t n = offset[4];
  std::vector<std::size_t> parent(n);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  const auto find = [&parent](std::size_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  for (std::size_t qa = 0; qa < 4; ++qa) {
    for (std::size_t qb = qa + 1; qb < 4; ++qb) {
      for (std::size_t a = 0; a < corners[qa].size(); ++a) {
        for (std::size_t b = 0; b < corners[qb].size(); ++b) {
          if (overlaps(corners[qa][a], corners[qb][b])) {
            parent[find(offset[qa] + a)] = find(offset[qb] + b);
          }
        }
      }
    }
  }
  // Components in increasing s: by their first interval at corner 0 (components are ordered
  // the same way at every corner, since a component crossing another would overlap it).
  std::vector<Component> out;
  if (corners[0].empty()) return out;
  for (std::size_t a = 0; a < corners[0].size(); ++a) {
    const std::size_t root = find(a);
    if (a > 0 && find(a - 1) == root) continue;  // same component as the previous interval
    Component component;
    bool spans = true;
    for (std::size_t q = 0; q < 4 && spans; ++q) {
      bool found = false;
      for (std::size_t m = 0; m < corners[q].size(); ++m) {
        if (find(offset[q] + m) != root) continue;
        if (!found) component.first[q] = m;
        component.last[q] = m;
        found = true;
      }
      spans = found;
    }
    if (spans) out.push_back(component);
  }
  return out;
}

// How much the interpolated end `end` (0: lo, 1: hi) of `component` may overstate the true
// end inside the cell: kCurvatureSafetyFactor (h_d^2 K_d + h_z^2 K_z) / 8 with the inward
// curvatures estimated from second differences on the cell's stencil, or a negative value
// when the end must not be interpolated (see docs/map_format.md, "The lookup between nodes").
double interpolationMarginM(const MapData& map, const CellFrame& cell,
                            const std::array<std::vector<Interval>, 4>& corners,
                            const Component& component, int end) {
  const double inward = end == 0 ? -1.0 : 1.0;  // lo bends inward when concave, hi when convex
  const auto hull = [&](std::size_t q) {
    return Interval{corners[q][component.first[q]].lo, corners[q][component.last[q]].hi};
  };
  const auto endOf = [end](const Interval& v) { return end == 0 ? v.lo : v.hi; };
  // The end must belong to the same piece at all four corners: the corners' end intervals
  // overlap pairwise. (Where a piece dies between nodes inside a component, e.g. one of two
  // merged balls, the outer end at one corner is another piece's, and the end jumps.)
  const auto endInterval = [&](std::size_t q) {
    return corners[q][end == 0 ? component.first[q] : component.last[q]];
  };
  for (std::size_t a = 0; a < 4; ++a) {
    for (std::size_t b = a + 1; b < 4; ++b) {
      if (!overlaps(endInterval(a), endInterval(b))) return -1.0;
    }
  }
  std::array<double, 2> inward_second_difference_m = {0.0, 0.0};  // d, z
  std::array<bool, 2> sampled = {false, false};
  // second[axis][row][side]: the second difference centred on the row's corner at that side.
  double second[2][2][2];
  bool have[2][2][2] = {};
  for (std::size_t q = 0; q < 4; ++q) {
    const Interval here = hull(q);
    for (int axis = 0; axis < 2; ++axis) {
      const std::size_t side_bit = axis == 0 ? 1u : 2u;
      const bool high_side = (q & side_bit) != 0;
      std::int32_t nj = cell.jNode(q), nk = cell.kNode(q);
      if (axis == 0) {
        nj = high_side ? cell.j1 + 1 : cell.j - 1;
      } else {
        nk = high_side ? cell.k1 + 1 : cell.k - 1;
      }
      if (nj < 0 || nj >= map.d_grid.count || nk < 0 || nk >= map.z_grid.count) continue;
      const std::vector<Interval> beyond = nodeIntervals(map, cell.i, nj, nk);
      bool any = false;
      Interval beyond_hull{kInf, -kInf};
      Interval beyond_end{kInf, -kInf};  // the end interval beyond: lowest (lo) or highest (hi)
      for (const Interval& v : beyond) {
        if (!overlaps(v, here)) continue;
        if (!any || end == 1) beyond_end = v;  // sorted: the first for lo, the last for hi
        any = true;
        beyond_hull.lo = std::min(beyond_hull.lo, v.lo);
        beyond_hull.hi = std::max(beyond_hull.hi, v.hi);
      }
      if (!any) continue;  // the component ends beyond this corner: no sample here
      // The same piece's end beyond the cell, or no curvature estimate from it.
      if (!overlaps(beyond_end, endInterval(q))) return -1.0;
      // The component merges with another one beyond the cell: its ends there belong to a
      // different shape; do not interpolate.
      for (std::size_t m = 0; m < corners[q].size(); ++m) {
        const bool mine = m >= component.first[q] && m <= component.last[q];
        if (!mine && overlaps(corners[q][m], beyond_hull)) return -1.0;
      }
      const std::size_t partner = q ^ side_bit;
      const double d2 = endOf(beyond_hull) - 2.0 * endOf(here) + endOf(hull(partner));
      const int row = (q & (axis == 0 ? 2u : 1u)) != 0 ? 1 : 0;
      second[axis][row][high_side ? 1 : 0] = d2;
      have[axis][row][high_side ? 1 : 0] = true;
      inward_second_difference_m[axis] = std::max(inward_second_difference_m[axis], inward * d2);
      sampled[axis] = true;
    }
  }
  if (!sampled[0] || !sampled[1]) return -1.0;
  // A step (an end jumping between two nodes, e.g. where a collision cut begins) shows as
  // an inward second difference at the node before it and an outward one at the node after
  // it: no curvature bound holds there. With both samples of a row: opposite signs, both
  // above the threshold. With one (a rim or the grid's edge beyond the other node), a step
  // cannot be told from curvature: an inward sample above the threshold is taken for one.
  const std::array<double, 2> spacing = {map.d_grid.spacing_m, map.z_grid.spacing_m};
  for (int axis = 0; axis < 2; ++axis) {
    const double step_m = ReachabilityLookup::kStepSecondDifferenceFraction * spacing[axis];
    for (int row = 0; row < 2; ++row) {
      const bool both = have[axis][row][0] && have[axis][row][1];
      if (both && second[axis][row][0] * second[axis][row][1] < 0.0 &&
          std::min(std::fabs(second[axis][row][0]), std::fabs(second[axis][row][1])) > step_m) {
        return -1.0;
      }
      for (int side = 0; side < 2; ++side) {
        if (!both && have[axis][row][side] && inward * second[axis][row][side] > step_m) return -1.0;
      }
    }
  }
  return ReachabilityLookup::kCurvatureSafetyFactor *
         (inward_second_difference_m[0] + inward_second_difference_m[1]) / 8.0;
}

// Coefficients of f00 + (f10 - f00) u + (f01 - f00) v + (f11 - f10 - f01 + f00) u v.
std::array<double, 4> bilinear(const std::array<double, 4>& corner_m) {
  return {corner_m[0], corner_m[1] - corner_m[0], corner_m[2] - corner_m[0],
          corner_m[3] - corner_m[2] - corner_m[1] + corner_m[0]};
}

void appendInterpolated(const MapData& map, const CellFrame& cell,
                        const std::array<std::vector<Interval>, 4>& corners,
                        std::vector<CellPiece>& out) {
  for (const Component& component : spanningComponents(corners)) {
    std::array<double, 4> lo_m{}, hi_m{};
    std::vector<Interval> gaps;  // open gaps (hi, next lo) of every corner
    for (std::size_t q = 0; q < 4; ++q) {
      lo_m[q] = corners[q][component.first[q]].lo;
      hi_m[q] = corners[q][component.last[q]].hi;
      for (std::size_t m = component.first[q]; m < component.last[q]; ++m) {
        gaps.push_back({corners[q][m].hi, corners[q][m + 1].lo});
      }
    }
    // An end that is interpolated is the interpolation alone (not also the four-corner end:
    // that would bring back the four-corner rule's assumption); one that is not is L4 / H4.
    double lo_const = *std::max_element(lo_m.begin(), lo_m.end());  // L4
    double hi_const = *std::min_element(hi_m.begin(), hi_m.end());  // H4
    std::array<double, 4> lo_bilinear = {-kInf, 0.0, 0.0, 0.0};
    std::array<double, 4> hi_bilinear = {kInf, 0.0, 0.0, 0.0};
    const double lo_margin = interpolationMarginM(map, cell, corners, component, 0);
    if (lo_margin >= 0.0) {
      lo_bilinear = bilinear(lo_m);
      lo_bilinear[0] += lo_margin;
      lo_const = -kInf;
    }
    const double hi_margin = interpolationMarginM(map, cell, corners, component, 1);
    if (hi_margin >= 0.0) {
      hi_bilinear = bilinear(hi_m);
      hi_bilinear[0] -= hi_margin;
      hi_const = kInf;
    }
    // The union of the gaps, merged, cuts the component's span [lo, hi] into pieces: piece
    // m runs from max(lo, the previous gap's end) to min(hi, the next gap's start).
    std::sort(gaps.begin(), gaps.end(),
              [](const Interval& x, const Interval& y) { return x.lo < y.lo; });
    std::vector<Interval> merged;
    for (const Interval& gap : gaps) {
      if (!merged.empty() && gap.lo <= merged.back().hi) {
        merged.back().hi = std::max(merged.back().hi, gap.hi);
      } else {
        merged.push_back(gap);
      }
    }
    double start = -kInf;
    for (std::size_t g = 0; g <= merged.size(); ++g) {
      const double stop = g < merged.size() ? merged[g].lo : kInf;
      CellPiece piece;
      piece.lo_const_m = std::max(lo_const, start);
      piece.lo_bilinear_m = lo_bilinear;
      piece.hi_const_m = std::min(hi_const, stop);
      piece.hi_bilinear_m = hi_bilinear;
      out.push_back(piece);
      if (g < merged.size()) start = merged[g].hi;
    }
  }
}

}  // namespace

void appendCellPieces(const MapData& map, std::size_t i, std::int32_t j, std::int32_t j1,
                      std::int32_t k, std::int32_t k1, LookupRule rule,
                      std::vector<CellPiece>& out) {
  const CellFrame cell{i, j, j1, k, k1};
  std::array<std::vector<Interval>, 4> corners;
  for (std::size_t q = 0; q < 4; ++q) {
    corners[q] = nodeIntervals(map, i, cell.jNode(q), cell.kNode(q));
  }
  if (rule == LookupRule::kFourCorner) {
    appendFourCorner(corners, out);
  } else {
    appendInterpolated(map, cell, corners, out);
  }
}

}  // namespace hwall::map::detail
