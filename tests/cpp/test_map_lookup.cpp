// Tests of the conservative lookup (hwall/map/map_lookup.hpp) on maps with exactly known
// answers: hand-written nodes, and exact plane slices of balls. The tests on 2 x 2 nodes hold
// for both rules (without a stencil the interpolated rule is the four-corner one); those that
// compare with the four-corner reference pin LookupRule::kFourCorner; the interpolated rule's
// own tests are at the end.
#include "hwall/map/map_lookup.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"

namespace {

using hwall::geometry::degToRad;
using hwall::geometry::kPi;
using hwall::geometry::wrapToPi;
using hwall::map::Grid1D;
using hwall::map::LookupBatchOutput;
using hwall::map::CellPiece;
using hwall::map::LookupResult;
using hwall::map::LookupRule;
using hwall::map::LookupStatus;
using hwall::map::MapData;
using hwall::map::ReachabilityLookup;

using Interval = std::pair<double, double>;
using NodeFunction = std::function<std::vector<Interval>(std::size_t, std::int32_t, std::int32_t)>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Grid1D grid(double origin_m, double spacing_m, std::int32_t count) {
  Grid1D g;
  g.origin_m = origin_m;
  g.spacing_m = spacing_m;
  g.count = count;
  return g;
}

// A valid MapData whose node (i, j, k) holds node_intervals(i, j, k).
MapData buildMap(std::vector<double> yaw_samples_rad, Grid1D d_grid, Grid1D z_grid,
                 const NodeFunction& node_intervals, double lookup_margin_m = 0.0) {
  MapData map;
  map.format_version = hwall::map::kMapFormatVersion;
  map.robot.robot_name = "test_robot";
  map.robot.tool_name = "test_tool";
  map.robot.urdf_sha256 = std::string(64, '0');
  map.robot.base_frame = "iiwa_link_0";
  map.robot.panel_frame = "panel";
  map.yaw_samples_rad = std::move(yaw_samples_rad);
  map.d_grid = d_grid;
  map.z_grid = z_grid;
  map.roll_free = false;
  map.lookup_margin_m = lookup_margin_m;
  map.joint_limit_margin_rad = 0.0;
  map.build_settings_json = "{}";
  map.node_begin.push_back(0);
  for (std::size_t i = 0; i < map.yaw_samples_rad.size(); ++i) {
    for (std::int32_t j = 0; j < d_grid.count; ++j) {
      for (std::int32_t k = 0; k < z_grid.count; ++k) {
        for (const Interval& interval : node_intervals(i, j, k)) {
          map.intervals_m.push_back(interval.first);
          map.intervals_m.push_back(interval.second);
        }
        map.node_begin.push_back(static_cast<std::uint32_t>(map.intervals_m.size() / 2));
      }
    }
  }
  return map;
}

struct Ball {
  Eigen::Vector3d center_m;
  double radius_m;
};

// Exact slices of a union of balls: on line (d, z) of yaw g the ball holds
// |s - t.c| <= sqrt(r^2 - (d - n.c)^2 - (z - c_z)^2). Overlapping slices are merged.
MapData ballMap(const std::vector<double>& yaw_samples_rad, Grid1D d_grid, Grid1D z_grid,
                const std::vector<Ball>& balls, double lookup_margin_m = 0.0) {
  const auto node = [&](std::size_t i, std::int32_t j, std::int32_t k) {
    const double g = yaw_samples_rad[i];
    const Eigen::Vector3d n(std::cos(g), std::sin(g), 0.0);
    const Eigen::Vector3d t(-std::sin(g), std::cos(g), 0.0);
    std::vector<Interval> slices;
    for (const Ball& ball : balls) {
      const double dd = d_grid.node(j) - n.dot(ball.center_m);
      const double dz = z_grid.node(k) - ball.center_m.z();
      const double h2 = ball.radius_m * ball.radius_m - dd * dd - dz * dz;
      if (h2 >= 0.0) {
        const double h = std::sqrt(h2);
        const double sc = t.dot(ball.center_m);
        slices.emplace_back(sc - h, sc + h);
      }
    }
    std::sort(slices.begin(), slices.end());
    std::vector<Interval> merged;
    for (const Interval& slice : slices) {
      if (!merged.empty() && slice.first <= merged.back().second) {
        merged.back().second = std::max(merged.back().second, slice.second);
      } else {
        merged.push_back(slice);
      }
    }
    return merged;
  };
  return buildMap(yaw_samples_rad, d_grid, z_grid, node, lookup_margin_m);
}

std::vector<double> paperYawSamples() {
  std::vector<double> yaws;
  for (int deg = -45; deg <= 45; deg += 15) {
    yaws.push_back(degToRad(deg));
  }
  return yaws;
}

// The rule of the header, straight from the nodes (no precomputed cells): nearest sample
// by brute force over all samples, then s in every corner's shrunk intervals.
struct NaiveAnswer {
  bool in_grid = false;
  bool reachable = false;
  std::int32_t sample_index = -1;
  double min_corner_distance_m = kInf;  // when reachable: distance to the nearest end
};

NaiveAnswer naiveLookup(const MapData& map, double wall_yaw_rad, const Eigen::Vector3d& p,
                        double margin_m) {
  NaiveAnswer answer;
  std::size_t best = 0;
  double best_distance = kInf;
  for (std::size_t i = 0; i < map.yaw_samples_rad.size(); ++i) {
    const double dist = std::fabs(wrapToPi(map.yaw_samples_rad[i] - wrapToPi(wall_yaw_rad)));
    if (dist < best_distance) {
      best_distance = dist;
      best = i;
    }
  }
  answer.sample_index = static_cast<std::int32_t>(best);
  const double g = map.yaw_samples_rad[best];
  const double d = std::cos(g) * p.x() + std::sin(g) * p.y();
  const double s = -std::sin(g) * p.x() + std::cos(g) * p.y();
  const double z = p.z();
  if (d < map.d_grid.node(0) || d > map.d_grid.last() || z < map.z_grid.node(0) ||
      z > map.z_grid.last()) {
    return answer;
  }
  answer.in_grid = true;
  const std::int32_t j = std::min<std::int32_t>(
      static_cast<std::int32_t>(std::floor((d - map.d_grid.origin_m) / map.d_grid.spacing_m)),
      map.d_grid.count - 2);
  const std::int32_t k = std::min<std::int32_t>(
      static_cast<std::int32_t>(std::floor((z - map.z_grid.origin_m) / map.z_grid.spacing_m)),
      map.z_grid.count - 2);
  answer.reachable = true;
  for (const std::int32_t jj : {j, j + 1}) {
    for (const std::int32_t kk : {k, k + 1}) {
      const std::size_t n = map.node_index(best, jj, kk);
      bool inside = false;
      for (std::uint32_t m = map.node_begin[n]; m < map.node_begin[n + 1]; ++m) {
        const double lo = map.intervals_m[2 * m] + margin_m;
        const double hi = map.intervals_m[2 * m + 1] - margin_m;
        if (lo <= s && s <= hi) {
          inside = true;
          answer.min_corner_distance_m =
              std::min(answer.min_corner_distance_m, std::min(s - lo, hi - s));
        }
      }
      answer.reachable = answer.reachable && inside;
    }
  }
  if (!answer.reachable) {
    answer.min_corner_distance_m = kInf;
  }
  return answer;
}

void expectInvariant(const LookupResult& r) {
  EXPECT_EQ(r.reachable, r.boundary_distance_m >= 0.0);
  EXPECT_EQ(r.reachable, r.status == LookupStatus::kReachable);
}

// Pose of the panel: z axis = board normal n(yaw) (horizontal), x horizontal, y up, then
// rolled by roll_rad about the normal.
Eigen::Isometry3d panelPose(double yaw_rad, const Eigen::Vector3d& p, double roll_rad = 0.0) {
  const Eigen::Vector3d z(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  const Eigen::Vector3d y0(0.0, 0.0, 1.0);
  const Eigen::Vector3d x0 = y0.cross(z);
  Eigen::Matrix3d R;
  R.col(0) = std::cos(roll_rad) * x0 + std::sin(roll_rad) * y0;
  R.col(1) = -std::sin(roll_rad) * x0 + std::cos(roll_rad) * y0;
  R.col(2) = z;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

// 2 x 2 nodes on yaw 0 (so d = x, s = y, z = z), d and z nodes at 0 and 0.1. The four
// corners' intervals differ; the cell's intersection is [-0.3, 0.3], its low end set by
// node (0, 1) and its high end by node (1, 1).
MapData twoByTwoMap(double lookup_margin_m = 0.0) {
  return buildMap({0.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                  [](std::size_t, std::int32_t j, std::int32_t k) -> std::vector<Interval> {
                    if (j == 0 && k == 0) return {{-0.5, 0.5}};
                    if (j == 1 && k == 0) return {{-0.4, 0.6}};
                    if (j == 0 && k == 1) return {{-0.3, 0.45}};
                    return {{-0.45, 0.3}};
                  },
                  lookup_margin_m);
}

TEST(ReachabilityLookup, RejectsAnInvalidMapWithTheValidatorsError) {
  MapData unsorted_yaws = twoByTwoMap();
  unsorted_yaws.yaw_samples_rad = {0.5, 0.1};
  unsorted_yaws.node_begin.resize(2 * 4 + 1, unsorted_yaws.node_begin.back());
  EXPECT_THROW(ReachabilityLookup{unsorted_yaws}, hwall::map::MapFileError);

  MapData short_table = twoByTwoMap();
  short_table.node_begin.pop_back();
  EXPECT_THROW(ReachabilityLookup{short_table}, hwall::map::MapFileError);
}

TEST(ReachabilityLookup, PrecomputesOneIntersectionPerCell) {
  const ReachabilityLookup lookup(twoByTwoMap());
  ASSERT_EQ(lookup.cellCountD(), 1);
  ASSERT_EQ(lookup.cellCountZ(), 1);
  ASSERT_EQ(lookup.cellBegin().size(), 2u);
  ASSERT_EQ(lookup.cellIntervals().size(), 2u);
  EXPECT_EQ(lookup.cellIntervals()[0], -0.3);
  EXPECT_EQ(lookup.cellIntervals()[1], 0.3);
}

TEST(ReachabilityLookup, BetweenNodesNeedsAllFourCorners) {
  const ReachabilityLookup lookup(twoByTwoMap());
  // Mid-cell. s = 0.4 is inside three corners' intervals but not node (1, 1)'s.
  const LookupResult inside = lookup.lookup(0.0, {0.05, 0.29, 0.05}, 0.0);
  EXPECT_EQ(inside.status, LookupStatus::kReachable);
  EXPECT_NEAR(inside.boundary_distance_m, 0.01, 1e-12);
  expectInvariant(inside);

  const LookupResult three_of_four = lookup.lookup(0.0, {0.05, 0.4, 0.05}, 0.0);
  EXPECT_EQ(three_of_four.status, LookupStatus::kUnreachable);
  EXPECT_NEAR(three_of_four.boundary_distance_m, -0.1, 1e-12);
  expectInvariant(three_of_four);

  const LookupResult low_side = lookup.lookup(0.0, {0.05, -0.31, 0.05}, 0.0);
  EXPECT_EQ(low_side.status, LookupStatus::kUnreachable);
  EXPECT_NEAR(low_side.boundary_distance_m, -0.01, 1e-12);

  EXPECT_DOUBLE_EQ(inside.d_m, 0.05);
  EXPECT_DOUBLE_EQ(inside.s_m, 0.29);
  EXPECT_DOUBLE_EQ(inside.z_m, 0.05);
  EXPECT_EQ(inside.sample_index, 0);
}

TEST(ReachabilityLookup, MarginShrinksEveryCornerAtBothEnds) {
  const ReachabilityLookup lookup(twoByTwoMap());
  const double margin = 0.02;
  const double eps = 1e-9;
  // High end 0.3 - margin, low end -0.3 + margin: just inside and just outside each.
  for (const double s : {0.3 - margin - eps, -0.3 + margin + eps}) {
    const LookupResult r = lookup.lookup(0.0, {0.05, s, 0.05}, margin);
    EXPECT_TRUE(r.reachable) << s;
    EXPECT_NEAR(r.boundary_distance_m, eps, 1e-12) << s;
  }
  for (const double s : {0.3 - margin + eps, -0.3 + margin - eps}) {
    const LookupResult r = lookup.lookup(0.0, {0.05, s, 0.05}, margin);
    EXPECT_FALSE(r.reachable) << s;
    EXPECT_NEAR(r.boundary_distance_m, -eps, 1e-12) << s;
    expectInvariant(r);
  }
  // Exactly on the shrunk end: reachable with distance 0 (closed intervals).
  const double on_end = -0.3 + margin;
  const LookupResult r = lookup.lookup(0.0, {0.05, on_end, 0.05}, margin);
  EXPECT_TRUE(r.reachable);
  EXPECT_GE(r.boundary_distance_m, 0.0);
  // A margin of half the cell's width or more leaves nothing.
  const LookupResult gone = lookup.lookup(0.0, {0.05, 0.0, 0.05}, 0.31);
  EXPECT_EQ(gone.status, LookupStatus::kUnreachable);
  EXPECT_EQ(gone.boundary_distance_m, -kInf);
}

TEST(ReachabilityLookup, DefaultMarginIsTheMapsLookupMargin) {
  const ReachabilityLookup lookup(twoByTwoMap(0.05));
  EXPECT_EQ(lookup.defaultMarginM(), 0.05);
  const Eigen::Vector3d p(0.05, 0.27, 0.05);  // inside by 0.03 < 0.05
  EXPECT_TRUE(lookup.lookup(0.0, p, 0.0).reachable);
  EXPECT_FALSE(lookup.lookup(0.0, p).reachable);
  EXPECT_FALSE(lookup.lookup(panelPose(0.0, p)).reachable);
  EXPECT_TRUE(lookup.lookup(panelPose(0.0, p), 0.0).reachable);
}

TEST(ReachabilityLookup, OutsideTheGridIsUnreachable) {
  const ReachabilityLookup lookup(twoByTwoMap());
  const double below = std::nextafter(0.0, -1.0);
  const double above = std::nextafter(0.1, 1.0);
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(below, 0.0, 0.05), Eigen::Vector3d(above, 0.0, 0.05),
        Eigen::Vector3d(0.05, 0.0, below), Eigen::Vector3d(0.05, 0.0, above),
        Eigen::Vector3d(5.0, 0.0, 5.0)}) {
    const LookupResult r = lookup.lookup(0.0, p, 0.0);
    EXPECT_EQ(r.status, LookupStatus::kOutsideGrid) << p.transpose();
    EXPECT_FALSE(r.reachable);
    EXPECT_EQ(r.boundary_distance_m, -kInf);
    EXPECT_EQ(r.sample_index, 0);  // the snap and the coordinates are still reported
    EXPECT_EQ(r.d_m, p.x());
  }
  // The grid's first and last nodes are inside it.
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.1, 0.0, 0.1)}) {
    EXPECT_EQ(lookup.lookup(0.0, p, 0.0).status, LookupStatus::kReachable) << p.transpose();
  }
}

TEST(ReachabilityLookup, OnTheLastNodeUsesTheLastCell) {
  // d nodes 0, 0.1, 0.2: node 1 is narrow, node 2 wide. On d = 0.2 the last cell (nodes 1
  // and 2) applies, so s = 0.2 is unreachable though node 2 alone would allow it.
  const MapData map = buildMap({0.0}, grid(0.0, 0.1, 3), grid(0.0, 0.1, 2),
                               [](std::size_t, std::int32_t j, std::int32_t) {
                                 return std::vector<Interval>{
                                     j == 1 ? Interval{-0.1, 0.1} : Interval{-0.5, 0.5}};
                               });
  const ReachabilityLookup lookup(map);
  EXPECT_FALSE(lookup.lookup(0.0, {0.2, 0.2, 0.1}, 0.0).reachable);
  EXPECT_TRUE(lookup.lookup(0.0, {0.2, 0.05, 0.1}, 0.0).reachable);
  EXPECT_EQ(lookup.lookup(0.0, {0.2, 0.2, 0.1}, 0.0).status, LookupStatus::kUnreachable);
}

TEST(ReachabilityLookup, LineWithTwoIntervals) {
  // Nodes (0, *) hold two intervals, nodes (1, *) one that spans both: the cell keeps two
  // pieces, [-0.5, -0.1] and [0.1, 0.5].
  const MapData map = buildMap({0.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                               [](std::size_t, std::int32_t j, std::int32_t) {
                                 if (j == 0) return std::vector<Interval>{{-0.5, -0.1}, {0.1, 0.5}};
                                 return std::vector<Interval>{{-0.6, 0.6}};
                               });
  const ReachabilityLookup lookup(map);
  ASSERT_EQ(lookup.cellIntervals().size(), 4u);

  const LookupResult gap = lookup.lookup(0.0, {0.05, 0.02, 0.05}, 0.0);
  EXPECT_EQ(gap.status, LookupStatus::kUnreachable);
  EXPECT_NEAR(gap.boundary_distance_m, -0.08, 1e-12);  // nearest end is 0.1
  const LookupResult left = lookup.lookup(0.0, {0.05, -0.3, 0.05}, 0.0);
  EXPECT_TRUE(left.reachable);
  EXPECT_NEAR(left.boundary_distance_m, 0.2, 1e-12);
  const LookupResult right = lookup.lookup(0.0, {0.05, 0.45, 0.05}, 0.0);
  EXPECT_TRUE(right.reachable);
  EXPECT_NEAR(right.boundary_distance_m, 0.05, 1e-12);
  // The margin widens the gap: 0.12 is inside [0.1, 0.5] but not [0.15, 0.45].
  const LookupResult near_gap = lookup.lookup(0.0, {0.05, 0.12, 0.05}, 0.05);
  EXPECT_FALSE(near_gap.reachable);
  EXPECT_NEAR(near_gap.boundary_distance_m, -0.03, 1e-12);
  // Beyond both pieces: distance to the nearer end.
  const LookupResult beyond = lookup.lookup(0.0, {0.05, -0.55, 0.05}, 0.0);
  EXPECT_NEAR(beyond.boundary_distance_m, -0.05, 1e-12);
  // A margin that erases both pieces (each 0.4 long) gives -inf.
  EXPECT_EQ(lookup.lookup(0.0, {0.05, 0.3, 0.05}, 0.21).boundary_distance_m, -kInf);
}

TEST(ReachabilityLookup, EmptyCellIsUnreachableWithMinusInfinity) {
  const MapData map = buildMap({0.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                               [](std::size_t, std::int32_t j, std::int32_t k) {
                                 if (j == 1 && k == 1) return std::vector<Interval>{};
                                 return std::vector<Interval>{{-0.5, 0.5}};
                               });
  const ReachabilityLookup lookup(map);
  const LookupResult r = lookup.lookup(0.0, {0.05, 0.0, 0.05}, 0.0);
  EXPECT_EQ(r.status, LookupStatus::kUnreachable);
  EXPECT_EQ(r.boundary_distance_m, -kInf);
}

MapData wrapMap() {
  return buildMap({degToRad(-170.0), degToRad(175.0)}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                  [](std::size_t, std::int32_t, std::int32_t) {
                    return std::vector<Interval>{{-1.0, 1.0}};
                  });
}

TEST(ReachabilityLookup, SnapsAcrossThePlusMinusPiWrap) {
  const ReachabilityLookup lookup(wrapMap());
  // -179 deg is 6 deg from 175 (across the wrap) and 9 deg from -170.
  for (const double query_deg : {-179.0, 181.0, -179.0 + 360.0 * 5, -179.0 - 360.0 * 3}) {
    const auto snap = lookup.snap(degToRad(query_deg));
    EXPECT_EQ(snap.sample_index, 1) << query_deg;
    EXPECT_DOUBLE_EQ(snap.sample_yaw_rad, degToRad(175.0));
    EXPECT_NEAR(snap.redirection_rad, degToRad(-6.0), 1e-9) << query_deg;
  }
  EXPECT_EQ(lookup.snap(degToRad(180.0)).sample_index, 1);   // 5 vs 10 deg
  EXPECT_EQ(lookup.snap(-kPi).sample_index, 1);              // -pi is +pi
  EXPECT_EQ(lookup.snap(degToRad(-176.0)).sample_index, 0);  // 6 vs 9 deg
  EXPECT_NEAR(lookup.snap(degToRad(-176.0)).redirection_rad, degToRad(6.0), 1e-9);
  EXPECT_EQ(lookup.snap(degToRad(0.0)).sample_index, 0);     // 170 vs 175 deg away
  EXPECT_EQ(lookup.snap(degToRad(3.0)).sample_index, 1);     // 172 vs 173 deg away
  // Exactly on a sample: no redirection.
  const auto on_sample = lookup.snap(degToRad(175.0));
  EXPECT_EQ(on_sample.sample_index, 1);
  EXPECT_EQ(on_sample.redirection_rad, 0.0);
}

TEST(ReachabilityLookup, RedirectionTurnsTheWallOntoTheSample) {
  const ReachabilityLookup lookup(ballMap(paperYawSamples(), grid(-1.0, 0.1, 21),
                                          grid(-1.0, 0.1, 21), {{{0.3, 0.0, 0.2}, 0.8}}));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> any_yaw(-20.0, 20.0);
  for (int n = 0; n < 2000; ++n) {
    const double wall_yaw = any_yaw(rng);
    const auto snap = lookup.snap(wall_yaw);
    ASSERT_GE(snap.sample_index, 0);
    ASSERT_GT(snap.redirection_rad, -kPi);
    ASSERT_LE(snap.redirection_rad, kPi);
    // wall yaw + redirection == sample yaw (mod 2 pi)
    EXPECT_NEAR(wrapToPi(wall_yaw + snap.redirection_rad - snap.sample_yaw_rad), 0.0, 1e-9);
    // and no other sample is nearer.
    for (const double g : lookup.map().yaw_samples_rad) {
      EXPECT_LE(std::fabs(snap.redirection_rad), std::fabs(wrapToPi(g - wall_yaw)) + 1e-12);
    }
  }
}

TEST(ReachabilityLookup, TiesSnapToTheLowerIndex) {
  // Exactly representable midpoints, so the two distances are equal in doubles too.
  const MapData map = buildMap({-1.0, 0.0, 1.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                               [](std::size_t, std::int32_t, std::int32_t) {
                                 return std::vector<Interval>{{-1.0, 1.0}};
                               });
  const ReachabilityLookup lookup(map);
  EXPECT_EQ(lookup.snap(0.5).sample_index, 1);
  EXPECT_EQ(lookup.snap(0.5).redirection_rad, -0.5);
  EXPECT_EQ(lookup.snap(-0.5).sample_index, 0);
  EXPECT_EQ(lookup.snap(-0.5).redirection_rad, -0.5);
  EXPECT_EQ(lookup.snap(std::nextafter(0.5, 1.0)).sample_index, 2);
  EXPECT_EQ(lookup.snap(std::nextafter(-0.5, 0.0)).sample_index, 1);
  // Two samples half a turn apart tie at both quarter turns: lower index either way.
  const MapData opposite = buildMap({-kPi / 2.0, kPi / 2.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                                    [](std::size_t, std::int32_t, std::int32_t) {
                                      return std::vector<Interval>{{-1.0, 1.0}};
                                    });
  const ReachabilityLookup lookup2(opposite);
  EXPECT_EQ(lookup2.snap(0.0).sample_index, 0);
}

TEST(ReachabilityLookup, AHalfTurnRedirectionIsPlusPi) {
  // (-pi, pi] is half-open: a wall facing exactly away from the only sample is turned by
  // +pi, never -pi, whichever way the difference comes out.
  const auto one_sample = [](double yaw_rad) {
    return buildMap({yaw_rad}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                    [](std::size_t, std::int32_t, std::int32_t) {
                      return std::vector<Interval>{{-1.0, 1.0}};
                    });
  };
  const ReachabilityLookup at_zero(one_sample(0.0));
  EXPECT_EQ(at_zero.snap(kPi).redirection_rad, kPi);
  EXPECT_EQ(at_zero.snap(-kPi).redirection_rad, kPi);
  EXPECT_EQ(at_zero.lookup(kPi, {0.05, 0.0, 0.05}, 0.0).redirection_rad, kPi);
  const ReachabilityLookup at_pi(one_sample(kPi));
  EXPECT_EQ(at_pi.snap(0.0).redirection_rad, kPi);
  EXPECT_EQ(at_pi.snap(kPi).redirection_rad, 0.0);
}

// The snap table must give exactly the answer of comparing against every sample, also
// right at the region boundaries, for close samples, samples at the wrap, one sample and
// many samples.
TEST(ReachabilityLookup, SnapTableAgreesWithComparingEverySample) {
  std::mt19937_64 rng(41);
  std::vector<double> many;
  std::uniform_real_distribution<double> any_sample(-kPi, kPi);
  while (many.size() < 40) {
    many.push_back(any_sample(rng));
    std::sort(many.begin(), many.end());
    many.erase(std::unique(many.begin(), many.end()), many.end());
  }
  const std::vector<std::vector<double>> sample_sets = {
      paperYawSamples(),
      {degToRad(-170.0), degToRad(175.0)},
      {0.0, 1e-5, 2e-5, 1.0},                  // a region far narrower than a table bin
      {-kPi + 0.01, 0.5, kPi},                 // samples at both ends of (-pi, pi]
      {std::nextafter(-kPi, 0.0), 0.5, kPi},   // two samples one rounding apart
      {0.0, 1e-16},                            // rounding picks the nearer one everywhere
      {0.3},
      many,                                    // binary-search path
  };
  for (const std::vector<double>& samples : sample_sets) {
    const ReachabilityLookup lookup(buildMap(samples, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                                             [](std::size_t, std::int32_t, std::int32_t) {
                                               return std::vector<Interval>{{-1.0, 1.0}};
                                             }));
    std::vector<double> yaws;
    std::uniform_real_distribution<double> any_yaw(-4.0, 4.0);
    for (int n = 0; n < 20000; ++n) yaws.push_back(any_yaw(rng));
    for (int bin = 0; bin <= 4096; ++bin) yaws.push_back(-kPi + bin * (2.0 * kPi / 4096.0));
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const double a = samples[i];
      const double b = samples[(i + 1) % samples.size()];
      const double gap = i + 1 < samples.size() ? b - a : b - a + 2.0 * kPi;
      double mid = wrapToPi(a + 0.5 * gap);
      double below = mid, above = mid;
      for (int ulp = 0; ulp < 4; ++ulp) {
        yaws.push_back(below);
        yaws.push_back(above);
        below = std::nextafter(below, -10.0);
        above = std::nextafter(above, 10.0);
      }
      yaws.push_back(a);
    }
    for (const double yaw : yaws) {
      const double q = wrapToPi(yaw);
      std::int32_t best = 0;
      double best_distance = kInf;
      double second_distance = kInf;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        const double dist = std::fabs(wrapToPi(samples[i] - q));
        if (dist < best_distance) {
          second_distance = best_distance;
          best_distance = dist;
          best = static_cast<std::int32_t>(i);
        } else if (dist < second_distance) {
          second_distance = dist;
        }
      }
      const auto snap = lookup.snap(yaw);
      ASSERT_GE(snap.sample_index, 0);
      const double chosen = samples[static_cast<std::size_t>(snap.sample_index)];
      ASSERT_EQ(snap.redirection_rad, wrapToPi(chosen - q)) << yaw;
      // With two samples this loop and the lookup compare the very same two distances, so
      // they must agree even where rounding decides.
      if (samples.size() <= 2 || second_distance - best_distance > 1e-12) {
        ASSERT_EQ(snap.sample_index, best) << "yaw " << yaw << " samples " << samples.size();
      } else {
        // Equidistant within rounding: either of the two is the nearest.
        ASSERT_LE(std::fabs(wrapToPi(chosen - q)), best_distance + 1e-12) << yaw;
      }
    }
  }
}

TEST(ReachabilityLookup, SnapOfANonFiniteYawIsInvalid) {
  const ReachabilityLookup lookup(wrapMap());
  EXPECT_EQ(lookup.snap(kNaN).sample_index, -1);
  EXPECT_EQ(lookup.snap(kInf).sample_index, -1);
  EXPECT_TRUE(std::isnan(lookup.snap(kNaN).redirection_rad));
}

TEST(ReachabilityLookup, UsesTheSnappedSamplesPlaneCoordinates) {
  // Yaw sample 90 deg: n = (0, 1, 0), t = (-1, 0, 0), so d = y and s = -x.
  const MapData map = buildMap({kPi / 2.0}, grid(0.0, 0.1, 2), grid(0.0, 0.1, 2),
                               [](std::size_t, std::int32_t, std::int32_t) {
                                 return std::vector<Interval>{{0.2, 0.4}};
                               });
  const ReachabilityLookup lookup(map);
  const LookupResult r = lookup.lookup(degToRad(80.0), {-0.3, 0.05, 0.05}, 0.0);
  EXPECT_EQ(r.sample_index, 0);
  EXPECT_NEAR(r.d_m, 0.05, 1e-15);
  EXPECT_NEAR(r.s_m, 0.3, 1e-15);
  EXPECT_TRUE(r.reachable);
  EXPECT_NEAR(r.redirection_rad, degToRad(10.0), 1e-12);
  EXPECT_FALSE(lookup.lookup(degToRad(80.0), {0.3, 0.05, 0.05}, 0.0).reachable);
}

TEST(ReachabilityLookup, InvalidInputsAreUnreachable) {
  const ReachabilityLookup lookup(twoByTwoMap());
  const Eigen::Vector3d good(0.05, 0.0, 0.05);
  std::vector<LookupResult> results = {
      lookup.lookup(kNaN, good, 0.0),
      lookup.lookup(kInf, good, 0.0),
      lookup.lookup(0.0, {kNaN, 0.0, 0.05}, 0.0),
      lookup.lookup(0.0, {0.05, -kInf, 0.05}, 0.0),
      lookup.lookup(0.0, {0.05, 0.0, kNaN}, 0.0),
      lookup.lookup(0.0, good, kNaN),
      lookup.lookup(0.0, good, kInf),
      lookup.lookup(0.0, good, -0.01),
  };
  for (std::size_t n = 0; n < results.size(); ++n) {
    const LookupResult& r = results[n];
    EXPECT_EQ(r.status, LookupStatus::kInvalidInput) << n;
    EXPECT_FALSE(r.reachable) << n;
    EXPECT_EQ(r.sample_index, -1) << n;
    EXPECT_TRUE(std::isnan(r.d_m)) << n;
    EXPECT_EQ(r.boundary_distance_m, -kInf) << n;
  }
  EXPECT_TRUE(lookup.lookup(0.0, good, 0.0).reachable);  // the same query, valid, is reachable
  EXPECT_STREQ(hwall::map::toString(LookupStatus::kInvalidInput), "invalid_input");
}

TEST(ReachabilityLookup, PoseQueriesUseTheNormalsYaw) {
  const ReachabilityLookup lookup(ballMap(paperYawSamples(), grid(-1.0, 0.05, 41),
                                          grid(-1.0, 0.05, 41), {{{0.3, 0.0, 0.2}, 0.8}}));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> coord(-0.6, 1.2);
  std::uniform_real_distribution<double> roll(-kPi, kPi);
  int reachable = 0;
  for (int n = 0; n < 2000; ++n) {
    const double wall_yaw = yaw(rng);
    const Eigen::Vector3d p(coord(rng), coord(rng) - 0.3, coord(rng) - 0.3);
    const LookupResult by_yaw = lookup.lookup(wall_yaw, p, 0.01);
    // The roll about the normal does not change the answer.
    const LookupResult by_pose = lookup.lookup(panelPose(wall_yaw, p, roll(rng)), 0.01);
    ASSERT_EQ(by_pose.status, by_yaw.status) << n;
    EXPECT_EQ(by_pose.sample_index, by_yaw.sample_index);
    EXPECT_NEAR(by_pose.redirection_rad, by_yaw.redirection_rad, 1e-12);
    EXPECT_NEAR(by_pose.s_m, by_yaw.s_m, 1e-12);
    reachable += by_pose.reachable ? 1 : 0;
  }
  EXPECT_GT(reachable, 100);  // the comparison covered reachable answers too
}

TEST(ReachabilityLookup, PoseWithATiltedOrNonUnitNormalIsInvalid) {
  const ReachabilityLookup lookup(twoByTwoMap());
  const Eigen::Vector3d p(0.05, 0.0, 0.05);
  ASSERT_TRUE(lookup.lookup(panelPose(0.0, p), 0.0).reachable);

  // Tilt the board about its horizontal x axis: the normal leaves the horizontal plane.
  const auto tilted = [&](double angle_rad) {
    Eigen::Isometry3d X = panelPose(0.0, p);
    X.linear() = X.linear() * Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitX());
    return X;
  };
  EXPECT_EQ(lookup.lookup(tilted(1e-3), 0.0).status, LookupStatus::kInvalidInput);
  EXPECT_EQ(lookup.lookup(tilted(-1e-3), 0.0).status, LookupStatus::kInvalidInput);
  EXPECT_EQ(lookup.lookup(tilted(1e-9), 0.0).status, LookupStatus::kReachable);  // rounding

  Eigen::Isometry3d scaled = panelPose(0.0, p);
  scaled.linear() *= 2.0;
  EXPECT_EQ(lookup.lookup(scaled, 0.0).status, LookupStatus::kInvalidInput);

  Eigen::Isometry3d with_nan = panelPose(0.0, p);
  with_nan.linear()(0, 0) = kNaN;
  EXPECT_EQ(lookup.lookup(with_nan, 0.0).status, LookupStatus::kInvalidInput);

  Eigen::Isometry3d facing_up = Eigen::Isometry3d::Identity();  // z axis = world z
  facing_up.translation() = p;
  EXPECT_EQ(lookup.lookup(facing_up, 0.0).status, LookupStatus::kInvalidInput);
}

TEST(ReachabilityLookup, PoseBatchOverRowMajorMatrices) {
  const ReachabilityLookup lookup(twoByTwoMap());
  const Eigen::Vector3d p(0.05, 0.1, 0.05);
  std::vector<double> poses;
  const auto push = [&](const Eigen::Matrix4d& X) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) poses.push_back(X(r, c));
    }
  };
  push(panelPose(0.0, p).matrix());
  push(panelPose(0.0, {0.05, 0.4, 0.05}).matrix());
  Eigen::Matrix4d projective = panelPose(0.0, p).matrix();
  projective(3, 0) = 0.5;
  push(projective);
  std::vector<std::uint8_t> status(3), reachable(3);
  std::vector<double> s(3);
  LookupBatchOutput out;
  out.status = status.data();
  out.reachable = reachable.data();
  out.s_m = s.data();
  lookup.lookupPoseBatch(poses.data(), 3, 0.0, out);
  EXPECT_EQ(status[0], static_cast<std::uint8_t>(LookupStatus::kReachable));
  EXPECT_EQ(reachable[0], 1);
  EXPECT_NEAR(s[0], 0.1, 1e-15);
  EXPECT_EQ(status[1], static_cast<std::uint8_t>(LookupStatus::kUnreachable));
  EXPECT_EQ(status[2], static_cast<std::uint8_t>(LookupStatus::kInvalidInput));
}

// A map with two balls, so some lines hold two intervals, and a non-zero margin.
MapData twoBallMap() {
  return ballMap(paperYawSamples(), grid(-0.2, 0.05, 29), grid(-0.5, 0.05, 25),
                 {{{0.5, -0.35, 0.1}, 0.3}, {{0.5, 0.35, 0.1}, 0.3}}, 0.01);
}

TEST(ReachabilityLookup, TwoBallMapHasLinesWithTwoIntervals) {
  const MapData map = twoBallMap();
  bool two = false;
  for (std::size_t n = 0; n + 1 < map.node_begin.size(); ++n) {
    two = two || map.node_begin[n + 1] - map.node_begin[n] == 2;
  }
  EXPECT_TRUE(two);
}

TEST(ReachabilityLookup, AgreesWithTheFourCornerRuleOnRandomQueries) {
  const MapData map = twoBallMap();
  const ReachabilityLookup lookup(map, LookupRule::kFourCorner);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> x(-0.3, 1.3);
  std::uniform_real_distribution<double> y(-0.8, 0.8);
  std::uniform_real_distribution<double> z(-0.6, 0.8);
  std::uniform_real_distribution<double> margin(0.0, 0.05);
  int reachable = 0, unreachable = 0, outside = 0;
  for (int n = 0; n < 200000; ++n) {
    const double wall_yaw = yaw(rng);
    const Eigen::Vector3d p(x(rng), y(rng), z(rng));
    const double m = n % 4 == 0 ? 0.0 : margin(rng);
    const LookupResult r = lookup.lookup(wall_yaw, p, m);
    const NaiveAnswer naive = naiveLookup(map, wall_yaw, p, m);
    ASSERT_EQ(r.sample_index, naive.sample_index) << n;
    ASSERT_EQ(r.status == LookupStatus::kOutsideGrid, !naive.in_grid) << n;
    // Conservative both ways: reachable exactly when every corner node allows it.
    ASSERT_EQ(r.reachable, naive.reachable) << n << " p " << p.transpose() << " m " << m;
    // The invariant reachable == (boundary distance >= 0).
    ASSERT_EQ(r.reachable, r.boundary_distance_m >= 0.0) << n;
    ASSERT_EQ(r.reachable, r.status == LookupStatus::kReachable) << n;
    if (r.reachable) {
      ASSERT_NEAR(r.boundary_distance_m, naive.min_corner_distance_m, 1e-12) << n;
      ++reachable;
    } else if (r.status == LookupStatus::kOutsideGrid) {
      ++outside;
    } else {
      ++unreachable;
    }
  }
  // The random queries covered every kind of answer.
  EXPECT_GT(reachable, 5000);
  EXPECT_GT(unreachable, 5000);
  EXPECT_GT(outside, 5000);
}

// Cells with more pieces than the padded table holds take the CSR path; both paths must
// give the rule's answer.
TEST(ReachabilityLookup, ManyPiecesPerCellTakeTheCsrPathWithTheSameAnswers) {
  const auto comb = [](std::size_t i, std::int32_t j, std::int32_t k) {
    // 6 teeth of width 0.1 every 0.2, shifted a little per node so corners differ.
    std::vector<Interval> teeth;
    const double shift = 0.01 * static_cast<double>((j * 3 + k * 5 + static_cast<std::int32_t>(i)) % 4);
    for (int t = 0; t < 6; ++t) {
      teeth.emplace_back(-0.6 + 0.2 * t + shift, -0.5 + 0.2 * t + shift);
    }
    return teeth;
  };
  const MapData map = buildMap(paperYawSamples(), grid(0.0, 0.1, 6), grid(0.0, 0.1, 5), comb);
  const ReachabilityLookup lookup(map, LookupRule::kFourCorner);
  ASSERT_EQ(lookup.paddedSlots(), 0);  // 6 pieces > kMaxPaddedSlots
  std::mt19937_64 rng(37);
  std::uniform_real_distribution<double> yaw(-0.9, 0.9);
  std::uniform_real_distribution<double> d(0.0, 0.5);
  std::uniform_real_distribution<double> s(-0.7, 0.7);
  std::uniform_real_distribution<double> z(0.0, 0.4);
  int reachable = 0;
  for (int n = 0; n < 50000; ++n) {
    const double wall_yaw = yaw(rng);
    const double g = lookup.snap(wall_yaw).sample_yaw_rad;
    const Eigen::Vector3d nrm(std::cos(g), std::sin(g), 0.0), tan(-std::sin(g), std::cos(g), 0.0);
    const Eigen::Vector3d p = d(rng) * nrm + s(rng) * tan + Eigen::Vector3d(0.0, 0.0, z(rng));
    const double margin = n % 3 == 0 ? 0.0 : 0.01;
    const LookupResult r = lookup.lookup(wall_yaw, p, margin);
    const NaiveAnswer naive = naiveLookup(map, wall_yaw, p, margin);
    ASSERT_EQ(r.reachable, naive.reachable) << n;
    ASSERT_EQ(r.reachable, r.boundary_distance_m >= 0.0) << n;
    if (r.reachable) {
      ASSERT_NEAR(r.boundary_distance_m, naive.min_corner_distance_m, 1e-12) << n;
      ++reachable;
    }
  }
  EXPECT_GT(reachable, 5000);
  // And the padded path is the one the two-ball map takes.
  EXPECT_EQ(ReachabilityLookup(twoBallMap(), LookupRule::kFourCorner).paddedSlots(), 2);
}

// Every query reads a window of paddedSlots() pieces from its cell's first: a cell with
// fewer pieces must not claim what the next cell's pieces (read into its window) claim.
TEST(ReachabilityLookup, AWindowReachingIntoTheNextCellClaimsOnlyItsOwnCellsPieces) {
  const auto nodes = [](std::size_t, std::int32_t j, std::int32_t) {
    if (j == 0) return std::vector<Interval>{{0.0, 0.1}};
    if (j == 1) return std::vector<Interval>{{0.0, 0.1}, {0.5, 0.6}, {0.8, 0.9}};
    return std::vector<Interval>{{0.5, 0.6}, {0.8, 0.9}};
  };
  // Cells (0, 0, 0) and (0, 1, 0): one piece [0, 0.1], then two pieces [0.5, 0.6], [0.8, 0.9].
  const MapData map = buildMap({0.0}, grid(0.0, 0.1, 3), grid(0.0, 0.1, 2), nodes);
  for (const LookupRule rule : {LookupRule::kFourCorner, LookupRule::kInterpolated}) {
    const ReachabilityLookup lookup(map, rule);
    ASSERT_EQ(lookup.paddedSlots(), 2);
    ASSERT_EQ(lookup.cellBegin()[1] - lookup.cellBegin()[0], 1u);
    // In the first cell (d < 0.1): only [0, 0.1]; in the second: the two pieces.
    EXPECT_TRUE(lookup.lookup(0.0, Eigen::Vector3d(0.05, 0.05, 0.05)).reachable);
    EXPECT_FALSE(lookup.lookup(0.0, Eigen::Vector3d(0.05, 0.55, 0.05)).reachable);
    EXPECT_FALSE(lookup.lookup(0.0, Eigen::Vector3d(0.05, 0.85, 0.05)).reachable);
    EXPECT_TRUE(lookup.lookup(0.0, Eigen::Vector3d(0.15, 0.55, 0.05)).reachable);
    EXPECT_TRUE(lookup.lookup(0.0, Eigen::Vector3d(0.15, 0.85, 0.05)).reachable);
    EXPECT_FALSE(lookup.lookup(0.0, Eigen::Vector3d(0.15, 0.05, 0.05)).reachable);
    // The last cell's window reaches past the table's last piece: nothing beyond is claimed.
    EXPECT_FALSE(lookup.lookup(0.0, Eigen::Vector3d(0.15, 0.7, 0.05)).reachable);
  }
}

TEST(ReachabilityLookup, UnreachableDistanceIsTheGapToTheNearestShrunkPiece) {
  const ReachabilityLookup lookup(twoBallMap());
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> yaw(-0.9, 0.9);
  std::uniform_real_distribution<double> x(-0.1, 1.1);
  std::uniform_real_distribution<double> y(-0.8, 0.8);
  std::uniform_real_distribution<double> z(-0.4, 0.6);
  int checked = 0;
  for (int n = 0; n < 20000; ++n) {
    const double wall_yaw = yaw(rng);
    const Eigen::Vector3d p(x(rng), y(rng), z(rng));
    const LookupResult r = lookup.lookup(wall_yaw, p, 0.01);
    if (r.status != LookupStatus::kUnreachable || !std::isfinite(r.boundary_distance_m)) {
      continue;
    }
    ++checked;
    // Moving s by |distance| toward the set reaches its boundary: one of the two points
    // s +- |distance| is reachable (on a shrunk end), the midway points are not.
    const double gap = -r.boundary_distance_m;
    const double g = r.sample_yaw_rad;
    const Eigen::Vector3d t(-std::sin(g), std::cos(g), 0.0);
    const bool plus = lookup.lookup(wall_yaw, p + (gap + 1e-12) * t, 0.01).reachable;
    const bool minus = lookup.lookup(wall_yaw, p - (gap + 1e-12) * t, 0.01).reachable;
    EXPECT_TRUE(plus || minus) << n;
    EXPECT_FALSE(lookup.lookup(wall_yaw, p + 0.5 * gap * t, 0.01).reachable) << n;
    EXPECT_FALSE(lookup.lookup(wall_yaw, p - 0.5 * gap * t, 0.01).reachable) << n;
  }
  EXPECT_GT(checked, 1000);
}

TEST(ReachabilityLookup, ReachableImpliesInsideTheExactBallForEveryOrientation) {
  const Eigen::Vector3d center(0.35, -0.1, 0.25);
  const double radius = 0.7;
  const double spacing = 0.04;
  const MapData map = ballMap(paperYawSamples(), grid(-0.6, spacing, 41), grid(-0.6, spacing, 41),
                              {{center, radius}});
  const ReachabilityLookup lookup(map);
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  int reachable = 0, deep_inside = 0;
  for (int n = 0; n < 200000; ++n) {
    const double wall_yaw = yaw(rng);
    const Eigen::Vector3d p = center + radius * Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const double margin = n % 2 == 0 ? 0.0 : 0.02;
    const LookupResult r = lookup.lookup(wall_yaw, p, margin);
    const double distance = (p - center).norm();
    if (r.reachable) {
      ++reachable;
      // Conservative: never reachable outside the ball, and the margin is kept along s:
      // p moved by the margin either way along the plane's horizontal is still inside.
      ASSERT_LE(distance, radius + 1e-12) << n << " p " << p.transpose();
      const double g = r.sample_yaw_rad;
      const Eigen::Vector3d t(-std::sin(g), std::cos(g), 0.0);
      ASSERT_LE((p + margin * t - center).norm(), radius + 1e-12) << n;
      ASSERT_LE((p - margin * t - center).norm(), radius + 1e-12) << n;
    }
    // Not needlessly conservative: a point deeper than a cell diagonal plus the margin,
    // inside the grid, is reachable.
    if (r.status != LookupStatus::kOutsideGrid &&
        distance <= radius - std::sqrt(2.0) * spacing - margin - 1e-9) {
      ++deep_inside;
      ASSERT_TRUE(r.reachable) << n << " p " << p.transpose();
    }
  }
  EXPECT_GT(reachable, 20000);
  EXPECT_GT(deep_inside, 10000);
}

TEST(ReachabilityLookup, BatchEqualsSingleQueries) {
  const ReachabilityLookup lookup(twoBallMap());
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> yaw(-4.0, 4.0);
  std::uniform_real_distribution<double> coord(-0.6, 1.2);
  const std::size_t count = 5000;
  std::vector<double> yaws(count), points(3 * count);
  for (std::size_t q = 0; q < count; ++q) {
    yaws[q] = yaw(rng);
    for (int c = 0; c < 3; ++c) points[3 * q + c] = coord(rng) - (c == 0 ? 0.0 : 0.4);
  }
  yaws[7] = kNaN;       // invalid inputs go through the batch too
  points[3 * 9 + 1] = kInf;

  std::vector<std::uint8_t> status(count), reachable(count), reachable_only(count);
  std::vector<std::int32_t> sample(count);
  std::vector<double> sample_yaw(count), redirection(count), d(count), s(count), z(count),
      distance(count);
  LookupBatchOutput all;
  all.status = status.data();
  all.reachable = reachable.data();
  all.sample_index = sample.data();
  all.sample_yaw_rad = sample_yaw.data();
  all.redirection_rad = redirection.data();
  all.d_m = d.data();
  all.s_m = s.data();
  all.z_m = z.data();
  all.boundary_distance_m = distance.data();
  LookupBatchOutput only;
  only.reachable = reachable_only.data();
  const double margin = 0.015;

  const auto same = [](double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; };
  for (const std::size_t stride : {std::size_t{1}, std::size_t{0}}) {
    lookup.lookupBatch(yaws.data() + (stride == 0 ? 3 : 0), stride, points.data(), count, margin, all);
    lookup.lookupBatch(yaws.data() + (stride == 0 ? 3 : 0), stride, points.data(), count, margin, only);
    int reachable_count = 0;
    for (std::size_t q = 0; q < count; ++q) {
      const double wall_yaw = stride == 0 ? yaws[3] : yaws[q];
      const LookupResult r = lookup.lookup(
          wall_yaw, Eigen::Vector3d(points[3 * q], points[3 * q + 1], points[3 * q + 2]), margin);
      ASSERT_EQ(status[q], static_cast<std::uint8_t>(r.status)) << q;
      ASSERT_EQ(reachable[q], r.reachable ? 1 : 0) << q;
      ASSERT_EQ(reachable_only[q], r.reachable ? 1 : 0) << q;
      ASSERT_EQ(sample[q], r.sample_index) << q;
      ASSERT_TRUE(same(sample_yaw[q], r.sample_yaw_rad)) << q;
      ASSERT_TRUE(same(redirection[q], r.redirection_rad)) << q;
      ASSERT_TRUE(same(d[q], r.d_m)) << q;
      ASSERT_TRUE(same(s[q], r.s_m)) << q;
      ASSERT_TRUE(same(z[q], r.z_m)) << q;
      ASSERT_TRUE(same(distance[q], r.boundary_distance_m)) << q;
      reachable_count += r.reachable ? 1 : 0;
    }
    EXPECT_GT(reachable_count, 100);
  }
  EXPECT_EQ(status[9], static_cast<std::uint8_t>(LookupStatus::kInvalidInput));

  std::vector<std::int32_t> snap_index(count);
  std::vector<double> snap_yaw(count), snap_redirection(count);
  lookup.snapBatch(yaws.data(), count, snap_index.data(), snap_yaw.data(), snap_redirection.data());
  for (std::size_t q = 0; q < count; ++q) {
    const auto snap = lookup.snap(yaws[q]);
    ASSERT_EQ(snap_index[q], snap.sample_index);
    ASSERT_TRUE(same(snap_redirection[q], snap.redirection_rad));
  }
  EXPECT_EQ(snap_index[7], -1);
}

// ---- the interpolated rule (map_lookup.hpp step 5) -----------------------------------------

// One yaw (0, so d = x, s = y), 5 x 5 nodes 0.1 apart, one interval per node from lo(d, z),
// hi(d, z).
MapData functionMap(const std::function<double(double, double)>& lo,
                    const std::function<double(double, double)>& hi) {
  const Grid1D g = grid(0.0, 0.1, 5);
  return buildMap({0.0}, g, g, [&](std::size_t, std::int32_t j, std::int32_t k) {
    const double d = g.node(j), z = g.node(k);
    return std::vector<Interval>{{lo(d, z), hi(d, z)}};
  });
}

bool reachableAt(const ReachabilityLookup& lookup, double d, double s, double z) {
  return lookup.lookup(0.0, Eigen::Vector3d(d, s, z), 0.0).reachable;
}

TEST(ReachabilityLookup, LinearEndsAreInterpolatedExactly) {
  // Linear ends: every second difference is 0, so no margin and the claim is the true set.
  const auto lo = [](double d, double z) { return -0.3 + 0.5 * d + 0.2 * z; };
  const auto hi = [](double d, double z) { return 0.4 - 0.3 * d + 0.1 * z; };
  const MapData map = functionMap(lo, hi);
  const ReachabilityLookup interpolated(map);
  const ReachabilityLookup four_corner(map, LookupRule::kFourCorner);
  EXPECT_EQ(interpolated.rule(), LookupRule::kInterpolated);
  for (const auto& [d, z] : std::vector<std::pair<double, double>>{{0.15, 0.15}, {0.03, 0.37}, {0.38, 0.02}}) {
    constexpr double eps = 1e-9;
    EXPECT_TRUE(reachableAt(interpolated, d, lo(d, z) + eps, z)) << d << " " << z;
    EXPECT_TRUE(reachableAt(interpolated, d, hi(d, z) - eps, z)) << d << " " << z;
    EXPECT_FALSE(reachableAt(interpolated, d, lo(d, z) - eps, z)) << d << " " << z;
    EXPECT_FALSE(reachableAt(interpolated, d, hi(d, z) + eps, z)) << d << " " << z;
    const LookupResult r = interpolated.lookup(0.0, Eigen::Vector3d(d, 0.0, z), 0.0);
    EXPECT_NEAR(r.boundary_distance_m, std::min(0.0 - lo(d, z), hi(d, z) - 0.0), 1e-12);
    // The four-corner rule refuses the stretch between its corners' ends.
    EXPECT_FALSE(reachableAt(four_corner, d, lo(d, z) + eps, z)) << d << " " << z;
  }
  // With a margin, both ends move in by it.
  const LookupResult r = interpolated.lookup(0.0, Eigen::Vector3d(0.15, lo(0.15, 0.15) + 0.004, 0.15), 0.005);
  EXPECT_FALSE(r.reachable);
  EXPECT_NEAR(r.boundary_distance_m, -0.001, 1e-12);
}

TEST(ReachabilityLookup, ConvexEndGetsTheCurvatureMargin) {
  // hi bends inward (convex) along z: second differences 2 * 2 * 0.1^2 = 0.04 m on both
  // sides (same sign: no step), so mu = F * (0 + 0.04) / 8.
  const auto lo = [](double, double) { return -0.5; };
  const auto hi = [](double, double z) { return 0.4 + 2.0 * (z - 0.2) * (z - 0.2); };
  const ReachabilityLookup lookup(functionMap(lo, hi));
  const double mu = ReachabilityLookup::kCurvatureSafetyFactor * 0.04 / 8.0;
  // Cell k = 2 (z 0.2 .. 0.3), mid-cell: bilinear hi 0.41, claim 0.41 - mu, true hi 0.405.
  EXPECT_TRUE(reachableAt(lookup, 0.15, 0.41 - mu - 1e-9, 0.25));
  EXPECT_FALSE(reachableAt(lookup, 0.15, 0.41 - mu + 1e-9, 0.25));
  EXPECT_LE(0.41 - mu, hi(0.15, 0.25));
  // The piece holds the margin in its constant coefficient.
  const std::size_t cell = lookup.cellIndex(0, 1, 2);
  const CellPiece& piece = lookup.cellPieces()[lookup.cellBegin()[cell]];
  EXPECT_NEAR(piece.hi_bilinear_m[0], 0.40 - mu, 1e-12);
  EXPECT_EQ(piece.hi_const_m, kInf);  // interpolated: no four-corner part
}

TEST(ReachabilityLookup, StepBetweenNodesIsNotInterpolated) {
  // hi steps up by 0.1 m between z nodes 0.2 and 0.3 (a cut face): second differences +0.1
  // and -0.1 at the two nodes, so hi keeps the four-corner end in that cell; lo (linear)
  // is still interpolated.
  const auto lo = [](double d, double) { return -0.3 + 0.5 * d; };
  const auto hi = [](double, double z) { return z > 0.25 ? 0.5 : 0.4; };
  const ReachabilityLookup lookup(functionMap(lo, hi));
  EXPECT_TRUE(reachableAt(lookup, 0.15, 0.4 - 1e-9, 0.25));
  EXPECT_FALSE(reachableAt(lookup, 0.15, 0.4 + 1e-9, 0.25));   // the interpolation would say 0.45
  EXPECT_TRUE(reachableAt(lookup, 0.15, lo(0.15, 0.0) + 1e-9, 0.25));  // lo interpolated
  // Away from the step (cell k = 0, z 0 .. 0.1), hi is interpolated (constant 0.4 there).
  EXPECT_TRUE(reachableAt(lookup, 0.15, 0.4 - 1e-9, 0.05));
}

TEST(ReachabilityLookup, ComponentMissingAtACornerClaimsNothing) {
  // The interval exists only for z <= 0.2: cell k = 2 has it at two corners only.
  const Grid1D g = grid(0.0, 0.1, 5);
  const MapData map = buildMap({0.0}, g, g, [&](std::size_t, std::int32_t, std::int32_t k) {
    return k <= 2 ? std::vector<Interval>{{-0.2, 0.2}} : std::vector<Interval>{};
  });
  const ReachabilityLookup lookup(map);
  EXPECT_TRUE(reachableAt(lookup, 0.15, 0.0, 0.15));
  EXPECT_FALSE(reachableAt(lookup, 0.15, 0.0, 0.201));
  EXPECT_TRUE(reachableAt(lookup, 0.15, 0.0, 0.199));  // the cell below has it at every corner
}

// The pieces' formula (map_lookup.hpp, CellPiece) evaluated directly: what the hot path must
// compute, on the padded path (two balls) and the CSR path (a comb of 6 teeth).
TEST(ReachabilityLookup, HotPathComputesThePieceFormula) {
  const auto comb = [](std::size_t i, std::int32_t j, std::int32_t k) {
    std::vector<Interval> teeth;
    const double shift = 0.01 * static_cast<double>((j * 3 + k * 5 + static_cast<std::int32_t>(i)) % 4);
    for (int t = 0; t < 6; ++t) teeth.emplace_back(-0.6 + 0.2 * t + shift, -0.5 + 0.2 * t + shift);
    return teeth;
  };
  const std::vector<MapData> maps = {twoBallMap(),
                                     buildMap(paperYawSamples(), grid(0.0, 0.1, 6), grid(0.0, 0.1, 5), comb)};
  for (const MapData& map : maps) {
    for (const LookupRule rule : {LookupRule::kInterpolated, LookupRule::kFourCorner}) {
      const ReachabilityLookup lookup(map, rule);
      std::mt19937_64 rng(41);
      std::uniform_real_distribution<double> d(map.d_grid.node(0), map.d_grid.last());
      std::uniform_real_distribution<double> s(-0.8, 0.8);
      std::uniform_real_distribution<double> z(map.z_grid.node(0), map.z_grid.last());
      int reachable = 0;
      for (int n = 0; n < 20000; ++n) {
        const std::size_t i = static_cast<std::size_t>(n) % map.yaw_samples_rad.size();
        const double g = map.yaw_samples_rad[i];
        const double dd = d(rng), ss = s(rng), zz = z(rng), margin = n % 2 == 0 ? 0.0 : 0.003;
        const Eigen::Vector3d p = dd * Eigen::Vector3d(std::cos(g), std::sin(g), 0.0) +
                                  ss * Eigen::Vector3d(-std::sin(g), std::cos(g), 0.0) +
                                  Eigen::Vector3d(0.0, 0.0, zz);
        const LookupResult r = lookup.lookup(g, p, margin);
        const double dcell = (r.d_m - map.d_grid.origin_m) / map.d_grid.spacing_m;
        const double zcell = (r.z_m - map.z_grid.origin_m) / map.z_grid.spacing_m;
        const std::int32_t j = std::min(static_cast<std::int32_t>(dcell), lookup.cellCountD() - 1);
        const std::int32_t k = std::min(static_cast<std::int32_t>(zcell), lookup.cellCountZ() - 1);
        const double u = std::clamp(dcell - j, 0.0, 1.0), v = std::clamp(zcell - k, 0.0, 1.0);
        const std::size_t cell = lookup.cellIndex(i, j, k);
        double best = -kInf;
        for (std::uint32_t m = lookup.cellBegin()[cell]; m < lookup.cellBegin()[cell + 1]; ++m) {
          const CellPiece& c = lookup.cellPieces()[m];
          const auto at = [u, v](const std::array<double, 4>& b) { return b[0] + b[1] * u + b[2] * v + b[3] * u * v; };
          const double lo = std::max(c.lo_const_m, at(c.lo_bilinear_m)) + margin;
          const double hi = std::min(c.hi_const_m, at(c.hi_bilinear_m)) - margin;
          if (lo <= hi) best = std::max(best, std::min(r.s_m - lo, hi - r.s_m));
        }
        ASSERT_EQ(r.reachable, best >= 0.0) << n;
        if (r.reachable) {
          ASSERT_NEAR(r.boundary_distance_m, best, 1e-12) << n;
          ++reachable;
        }
      }
      EXPECT_GT(reachable, 1000);
    }
  }
}

// A shell (a ball minus a ball): the inner ends curve the unsafe way and the interval splits
// where lines pass the hole. The interpolated rule claims nothing outside the shell, and more
// of it than the four-corner rule. (tests/python/test_lookup_interpolated.py does the same on
// more solids, with cuts and steps.)
TEST(ReachabilityLookup, ShellIsNeverOverclaimed) {
  const Eigen::Vector3d center(0.0, 0.0, 0.34);
  const double outer = 0.8, inner = 0.231;
  const Eigen::Vector3d hole(0.013, 0.007, 0.353);
  const Grid1D dg = grid(-0.85, 0.05, 36), zg = grid(-0.5, 0.05, 29);
  const MapData map = buildMap({0.0}, dg, zg, [&](std::size_t, std::int32_t j, std::int32_t k) {
    const double d = dg.node(j), z = zg.node(k);
    std::vector<Interval> out;
    const double r2 = outer * outer - (d - center.x()) * (d - center.x()) - (z - center.z()) * (z - center.z());
    if (r2 < 0.0) return out;
    const double lo = center.y() - std::sqrt(r2), hi = center.y() + std::sqrt(r2);
    const double h2 = inner * inner - (d - hole.x()) * (d - hole.x()) - (z - hole.z()) * (z - hole.z());
    if (h2 <= 0.0) {
      out.emplace_back(lo, hi);
    } else {
      out.emplace_back(lo, hole.y() - std::sqrt(h2));
      out.emplace_back(hole.y() + std::sqrt(h2), hi);
    }
    return out;
  });
  const ReachabilityLookup interpolated(map);
  const ReachabilityLookup four_corner(map, LookupRule::kFourCorner);
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> d(dg.node(0), dg.last()), s(-0.9, 0.9), z(zg.node(0), zg.last());
  int in_shell = 0, claimed_new = 0, claimed_old = 0;
  for (int n = 0; n < 400000; ++n) {
    const Eigen::Vector3d p(d(rng), s(rng), z(rng));
    const bool truth = (p - center).norm() <= outer && (p - hole).norm() >= inner;
    const bool a = interpolated.lookup(0.0, p, 0.0).reachable;
    ASSERT_FALSE(a && !truth) << "claimed outside the shell at " << p.transpose();
    in_shell += truth ? 1 : 0;
    claimed_new += a ? 1 : 0;
    claimed_old += four_corner.lookup(0.0, p, 0.0).reachable && truth ? 1 : 0;
  }
  EXPECT_GT(claimed_new, claimed_old + in_shell / 50);  // at least 2 % of the shell more
}

TEST(ReachabilityLookup, RuleNames) {
  EXPECT_STREQ(hwall::map::toString(LookupRule::kInterpolated), "interpolated");
  EXPECT_STREQ(hwall::map::toString(LookupRule::kFourCorner), "four_corner");
}

}  // namespace


// ---- refinement (format version 2) ---------------------------------------------------------

// A rim between two z nodes: the interval exists for z <= 0.23 only. The base cell k = 2
// (z 0.2 .. 0.3) has it at two corners and claims nothing; refined 5 x 5 (sub-nodes every
// 20 mm), its sub-cells up to z 0.22 claim it, from the sub-lines.
TEST(ReachabilityLookup, RefinedCellAnswersFromItsSubLines) {
  const Grid1D g = grid(0.0, 0.1, 5);
  const auto truth = [](double z) {
    return z <= 0.23 ? std::vector<Interval>{{-0.2, 0.2}} : std::vector<Interval>{};
  };
  MapData map = buildMap({0.0}, g, g, [&](std::size_t, std::int32_t, std::int32_t k) { return truth(g.node(k)); });
  const ReachabilityLookup base(map);
  EXPECT_FALSE(reachableAt(base, 0.15, 0.0, 0.21));

  const std::int32_t r = 5;
  map.format_version = hwall::map::kMapFormatVersionRefined;
  map.refinement.subdivisions = r;
  map.refinement.line_begin.push_back(0);
  for (std::int32_t j = 0; j < 4; ++j) {
    map.refinement.cells.push_back(static_cast<std::uint32_t>(map.cell_index(0, j, 2)));
    std::vector<std::vector<Interval>> lines(map.refinement.linesPerCell());
    for (std::int32_t a = 0; a <= r; ++a) {
      for (std::int32_t b = 0; b <= r; ++b) {
        const std::int32_t slot = hwall::map::MapRefinement::subLineSlot(a, b, r);
        if (slot >= 0) lines[static_cast<std::size_t>(slot)] = truth(g.node(2) + 0.1 * b / r);
      }
    }
    for (const auto& line : lines) {
      for (const auto& [lo, hi] : line) {
        map.refinement.intervals_m.push_back(lo);
        map.refinement.intervals_m.push_back(hi);
      }
      map.refinement.line_begin.push_back(static_cast<std::uint32_t>(map.refinement.intervals_m.size() / 2));
    }
  }
  for (const LookupRule rule : {LookupRule::kInterpolated, LookupRule::kFourCorner}) {
    const ReachabilityLookup refined(map, rule);
    EXPECT_TRUE(reachableAt(refined, 0.15, 0.0, 0.21)) << toString(rule);
    EXPECT_TRUE(reachableAt(refined, 0.37, 0.19, 0.219)) << toString(rule);
    EXPECT_FALSE(reachableAt(refined, 0.15, 0.0, 0.221)) << toString(rule);  // sub-cell 0.22 .. 0.24
    EXPECT_FALSE(reachableAt(refined, 0.15, 0.0, 0.25)) << toString(rule);
    EXPECT_FALSE(reachableAt(refined, 0.15, 0.21, 0.21)) << toString(rule);
    EXPECT_TRUE(reachableAt(refined, 0.15, 0.0, 0.15)) << toString(rule);  // an unrefined cell
    // The sub-cells' pieces follow the base cells in the table.
    EXPECT_EQ(refined.cellBegin().size(), 4u * 4u + 4u * r * r + 1u);
    const std::size_t sub = refined.refinedSubCellIndex(1, 2, 0);
    EXPECT_GT(refined.cellBegin()[sub + 1], refined.cellBegin()[sub]);
    const std::size_t empty_sub = refined.refinedSubCellIndex(1, 2, 2);
    EXPECT_EQ(refined.cellBegin()[empty_sub + 1], refined.cellBegin()[empty_sub]);
  }
}
