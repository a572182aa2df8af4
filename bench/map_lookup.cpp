// Single-query cost of the conservative reachability lookup (hwall/map/map_lookup.hpp): the
// default interpolated rule, against the four-corner rule (the rule before issue 12, same
// code path, its own cell table) and a naive four-corner lookup that searches the corner
// nodes' intervals at query time, all in the same run.
//
// Map: 7 yaw samples (-45..45 deg), 38 d planes x 31 heights at 50 mm (the size of the
// H-Wall authors' maps), exact slices of two overlapping balls, so some lines hold two
// intervals. Queries: 2^20 random wall yaws in [-60, 60] deg and random points whose plane
// coordinates fall inside the grid (so many that the branch predictor cannot learn their
// answers). Before any timing (a fast wrong answer is worthless): the four-corner lookup, the
// naive one and the batch agree on every query; the interpolated lookup agrees with its
// batch and claims no point outside the balls that the four-corner rule does not claim too
// (between two balls the four-corner rule can claim a point of the waist outside both:
// its documented limit, docs/map_format.md). Then the same on the shipped
// roll-fixed map (maps/iiwa7_board_roll_fixed.hwmap), if present: real cells, more pieces.
//
// Prints (ns per query: the minimum over repeats of the mean over all queries):
//   lookup_single_ns (interpolated), lookup_single_four_corner_ns, lookup_single_naive_ns,
//   lookup_batch_reachable_ns (interpolated), speedup_vs_naive, and on the shipped map
//   lookup_single_shipped_ns, lookup_single_shipped_four_corner_ns; lookup_single_refined_ns on
//   the two-ball map refined 5 x 5 where its topology changes (format version 2); with a map
//   file as argument (hwall map refine's output), lookup_single_refined_map_ns beside
//   lookup_single_refined_map_base_ns (the same map without its refinement section)
// HWALL_BENCH_CPU_TIME=1 times with the thread's CPU clock instead of the wall clock (for a
// machine shared with other jobs; the clock used is printed).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/map/map_lookup.hpp"

namespace {

using hwall::geometry::degToRad;
using hwall::map::LookupResult;
using hwall::map::MapData;
using hwall::map::ReachabilityLookup;

struct Ball {
  Eigen::Vector3d center_m;
  double radius_m;
};

std::vector<Ball> benchBalls() { return {{{0.1, 0.0, 0.34}, 0.8}, {{0.6, 0.9, 0.3}, 0.35}}; }

// The union of the balls' chords on line (d, z) of the plane with normal n, horizontal t.
std::vector<std::pair<double, double>> ballSlices(const std::vector<Ball>& balls, const Eigen::Vector3d& n,
                                                  const Eigen::Vector3d& t, double d_m, double z_m) {
  std::vector<std::pair<double, double>> slices;
  for (const Ball& ball : balls) {
    const double dd = d_m - n.dot(ball.center_m);
    const double dz = z_m - ball.center_m.z();
    const double h2 = ball.radius_m * ball.radius_m - dd * dd - dz * dz;
    if (h2 >= 0.0) {
      const double sc = t.dot(ball.center_m), h = std::sqrt(h2);
      slices.emplace_back(sc - h, sc + h);
    }
  }
  std::sort(slices.begin(), slices.end());
  std::vector<std::pair<double, double>> merged;
  for (const auto& slice : slices) {
    if (!merged.empty() && slice.first <= merged.back().second) {
      merged.back().second = std::max(merged.back().second, slice.second);
    } else {
      merged.push_back(slice);
    }
  }
  return merged;
}

MapData benchMap(const std::vector<Ball>& balls);

// The bench map with a refinement section (format version 2): every cell whose corners hold
// different numbers of intervals (the rim, the two balls meeting) cut r x r, exact sub-lines.
MapData refinedBenchMap(const std::vector<Ball>& balls, std::int32_t r) {
  MapData map = benchMap(balls);
  map.format_version = hwall::map::kMapFormatVersionRefined;
  map.refinement.subdivisions = r;
  map.refinement.line_begin.push_back(0);
  const auto count = [&](std::size_t i, std::int32_t j, std::int32_t k) {
    const std::size_t node = map.node_index(i, j, k);
    return map.node_begin[node + 1] - map.node_begin[node];
  };
  for (std::size_t i = 0; i < map.orientation_count(); ++i) {
    const double g = map.yaw_samples_rad[i];
    const Eigen::Vector3d n(std::cos(g), std::sin(g), 0.0), t(-std::sin(g), std::cos(g), 0.0);
    for (std::int32_t j = 0; j + 1 < map.d_grid.count; ++j) {
      for (std::int32_t k = 0; k + 1 < map.z_grid.count; ++k) {
        const auto c = count(i, j, k);
        if (c == count(i, j + 1, k) && c == count(i, j, k + 1) && c == count(i, j + 1, k + 1)) continue;
        map.refinement.cells.push_back(static_cast<std::uint32_t>(map.cell_index(i, j, k)));
        std::vector<std::vector<std::pair<double, double>>> lines(map.refinement.linesPerCell());
        for (std::int32_t a = 0; a <= r; ++a) {
          for (std::int32_t b = 0; b <= r; ++b) {
            const std::int32_t slot = hwall::map::MapRefinement::subLineSlot(a, b, r);
            if (slot < 0) continue;
            lines[static_cast<std::size_t>(slot)] =
                ballSlices(balls, n, t, map.d_grid.node(j) + map.d_grid.spacing_m * a / r,
                           map.z_grid.node(k) + map.z_grid.spacing_m * b / r);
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
    }
  }
  hwall::map::validateMapData(map);
  return map;
}

MapData benchMap(const std::vector<Ball>& balls) {
  MapData map;
  map.format_version = hwall::map::kMapFormatVersion;
  map.robot = {"bench_robot", "bench_tool", std::string(64, 'a'), "iiwa_link_0", "panel"};
  for (int deg = -45; deg <= 45; deg += 15) map.yaw_samples_rad.push_back(degToRad(deg));
  map.d_grid = {-0.8, 0.05, 38};
  map.z_grid = {-0.5, 0.05, 31};
  map.lookup_margin_m = 0.01;
  map.build_settings_json = "{\"builder\":\"bench/map_lookup.cpp\"}";
  map.node_begin.push_back(0);
  for (const double g : map.yaw_samples_rad) {
    const Eigen::Vector3d n(std::cos(g), std::sin(g), 0.0), t(-std::sin(g), std::cos(g), 0.0);
    for (std::int32_t j = 0; j < map.d_grid.count; ++j) {
      for (std::int32_t k = 0; k < map.z_grid.count; ++k) {
        for (const auto& interval : ballSlices(balls, n, t, map.d_grid.node(j), map.z_grid.node(k))) {
          map.intervals_m.push_back(interval.first);
          map.intervals_m.push_back(interval.second);
        }
        map.node_begin.push_back(static_cast<std::uint32_t>(map.intervals_m.size() / 2));
      }
    }
  }
  return map;
}

// The baseline: same snap and plane coordinates, then each of the four corner nodes'
// interval lists is searched for s at query time.
struct NaiveLookup {
  const ReachabilityLookup& lookup;
  const MapData& map;
  std::vector<double> cos_yaw, sin_yaw;  // precomputed like the real lookup's

  NaiveLookup(const ReachabilityLookup& l, const MapData& m) : lookup(l), map(m) {
    for (const double g : map.yaw_samples_rad) {
      cos_yaw.push_back(std::cos(g));
      sin_yaw.push_back(std::sin(g));
    }
  }

  bool reachable(double wall_yaw_rad, const Eigen::Vector3d& p, double margin_m,
                 double* boundary_distance_m) const {
    const auto snap = lookup.snap(wall_yaw_rad);
    const std::size_t i = static_cast<std::size_t>(snap.sample_index);
    const double c = cos_yaw[i], s = sin_yaw[i];
    const double d_m = c * p.x() + s * p.y();
    const double s_m = -s * p.x() + c * p.y();
    const double z_m = p.z();
    *boundary_distance_m = -std::numeric_limits<double>::infinity();
    if (d_m < map.d_grid.node(0) || d_m > map.d_grid.last() || z_m < map.z_grid.node(0) ||
        z_m > map.z_grid.last()) {
      return false;
    }
    const std::int32_t j = std::min(
        static_cast<std::int32_t>((d_m - map.d_grid.origin_m) / map.d_grid.spacing_m),
        map.d_grid.count - 2);
    const std::int32_t k = std::min(
        static_cast<std::int32_t>((z_m - map.z_grid.origin_m) / map.z_grid.spacing_m),
        map.z_grid.count - 2);
    double distance = std::numeric_limits<double>::infinity();
    for (const std::int32_t jj : {j, j + 1}) {
      for (const std::int32_t kk : {k, k + 1}) {
        const std::size_t node = map.node_index(i, jj, kk);
        bool inside = false;
        for (std::uint32_t m = map.node_begin[node]; m < map.node_begin[node + 1]; ++m) {
          const double lo = map.intervals_m[2 * m] + margin_m;
          const double hi = map.intervals_m[2 * m + 1] - margin_m;
          if (lo <= s_m && s_m <= hi) {
            inside = true;
            distance = std::min(distance, std::min(s_m - lo, hi - s_m));
            break;
          }
        }
        if (!inside) return false;
      }
    }
    *boundary_distance_m = distance;
    return true;
  }
};

bool threadCpuTime() {
  static const bool on = [] {
    const char* value = std::getenv("HWALL_BENCH_CPU_TIME");
    return value != nullptr && std::string(value) == "1";
  }();
  return on;
}

double threadCpuNs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

template <typename F>
double minMeanNs(int repeats, std::size_t count, F&& pass) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < repeats; ++r) {
    if (threadCpuTime()) {
      // HWALL_BENCH_CPU_TIME=1: the thread's CPU time, not the wall clock: on a machine
      // shared with other jobs the time the thread waits for a core is left out.
      const double start = threadCpuNs();
      pass();
      best = std::min(best, (threadCpuNs() - start) / static_cast<double>(count));
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    pass();
    const auto stop = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(stop - start).count();
    best = std::min(best, ns / static_cast<double>(count));
  }
  return best;
}


struct Queries {
  std::vector<double> yaws;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> points_xyz;
};

// Random wall yaws in [-60, 60] deg and points whose plane coordinates on the snapped sample
// fall inside the grid, s in [s_lo, s_hi].
Queries randomQueries(const ReachabilityLookup& lookup, std::size_t count, double s_lo, double s_hi,
                      std::uint64_t seed) {
  const MapData& map = lookup.map();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> yaw(degToRad(-60.0), degToRad(60.0));
  std::uniform_real_distribution<double> d(map.d_grid.node(0), map.d_grid.last());
  std::uniform_real_distribution<double> s(s_lo, s_hi);
  std::uniform_real_distribution<double> z(map.z_grid.node(0), map.z_grid.last());
  Queries q;
  q.yaws.resize(count);
  q.points.resize(count);
  q.points_xyz.resize(3 * count);
  for (std::size_t n = 0; n < count; ++n) {
    q.yaws[n] = yaw(rng);
    const double g = lookup.snap(q.yaws[n]).sample_yaw_rad;
    const Eigen::Vector3d normal(std::cos(g), std::sin(g), 0.0), t(-std::sin(g), std::cos(g), 0.0);
    q.points[n] = d(rng) * normal + s(rng) * t + Eigen::Vector3d(0.0, 0.0, z(rng));
    for (int c = 0; c < 3; ++c) q.points_xyz[3 * n + c] = q.points[n][c];
  }
  return q;
}

// "# ... cells by piece count: 0: n0, 1: n1, ...": how the cell table's pieces spread, and the
// size of the table a lookup reads (10 doubles per piece; each query reads a window of the
// padded-slots count from its cell's first piece).
void printPieceCounts(const char* label, const ReachabilityLookup& lookup) {
  const auto& begin = lookup.cellBegin();
  std::vector<std::size_t> histogram;
  for (std::size_t c = 0; c + 1 < begin.size(); ++c) {
    const std::size_t n = begin[c + 1] - begin[c];
    if (histogram.size() <= n) histogram.resize(n + 1, 0);
    ++histogram[n];
  }
  std::printf("# %s: %zu table cells, %zu pieces (%.2f MB), window %d pieces; cells by piece count:", label,
              begin.size() - 1, lookup.cellPieces().size(),
              static_cast<double>(lookup.cellPieces().size()) * 10 * sizeof(double) / 1e6, lookup.paddedSlots());
  for (std::size_t n = 0; n < histogram.size(); ++n) std::printf(" %zu: %zu", n, histogram[n]);
  std::printf("\n");
}

// Mean ns of one single lookup over all queries (minimum over repeats). The harness adds no
// branch of its own on the answer (that would be mispredicted like one in the lookup): it
// counts and sums the finite coordinates.
double singleNs(const ReachabilityLookup& lookup, const Queries& q, double margin_m, int repeats) {
  static volatile double sink = 0.0;
  const std::size_t count = q.yaws.size();
  return minMeanNs(repeats, count, [&] {
    std::size_t reachable_sum = 0;
    double acc = 0.0;
    for (std::size_t n = 0; n < count; ++n) {
      const LookupResult r = lookup.lookup(q.yaws[n], q.points[n], margin_m);
      reachable_sum += r.reachable ? 1u : 0u;
      acc += r.s_m;
    }
    sink = sink + acc + static_cast<double>(reachable_sum);
  });
}

}  // namespace

int main(int argc, char** argv) {
  using hwall::map::LookupRule;
  const std::vector<Ball> balls = benchBalls();
  const MapData map = benchMap(balls);
  const ReachabilityLookup lookup(map);  // the default: interpolated
  const ReachabilityLookup four_corner(map, LookupRule::kFourCorner);
  const NaiveLookup naive(four_corner, four_corner.map());
  const double margin_m = map.lookup_margin_m;

  // A few thousand queries repeated would let the branch predictor learn their answers
  // and hide what a real, unpredictable query costs. The inputs stream from memory in
  // order (prefetched), so the timing is still the lookup's.
  const std::size_t count = std::size_t{1} << 20;
  const Queries q = randomQueries(lookup, count, -1.2, 1.4, 42);

  // Correctness first.
  std::vector<std::uint8_t> batch_reachable(count);
  hwall::map::LookupBatchOutput batch_out;
  batch_out.reachable = batch_reachable.data();
  lookup.lookupBatch(q.yaws.data(), 1, q.points_xyz.data(), count, margin_m, batch_out);
  std::size_t reachable_count = 0, four_corner_count = 0, outside_count = 0;
  for (std::size_t n = 0; n < count; ++n) {
    const LookupResult fast = lookup.lookup(q.yaws[n], q.points[n], margin_m);
    const LookupResult old = four_corner.lookup(q.yaws[n], q.points[n], margin_m);
    double naive_distance = 0.0;
    const bool slow = naive.reachable(q.yaws[n], q.points[n], margin_m, &naive_distance);
    const bool distance_ok = !old.reachable || old.boundary_distance_m == naive_distance;
    bool in_a_ball = false;
    for (const Ball& ball : balls) in_a_ball = in_a_ball || (q.points[n] - ball.center_m).norm() <= ball.radius_m;
    if (old.reachable != slow || !distance_ok || (batch_reachable[n] != 0) != fast.reachable ||
        fast.reachable != (fast.boundary_distance_m >= 0.0) ||
        (fast.reachable && !in_a_ball && !old.reachable)) {
      std::fprintf(stderr,
                   "map_lookup: query %zu disagrees (interpolated %d dist %.17g, batch %d, four-corner "
                   "%d dist %.17g, naive %d dist %.17g, in a ball %d): not timing a wrong answer\n",
                   n, fast.reachable, fast.boundary_distance_m, batch_reachable[n], old.reachable,
                   old.boundary_distance_m, slow, naive_distance, in_a_ball);
      return 1;
    }
    reachable_count += fast.reachable ? 1 : 0;
    four_corner_count += old.reachable ? 1 : 0;
    outside_count += fast.status == hwall::map::LookupStatus::kOutsideGrid ? 1 : 0;
  }
  if (outside_count != 0 || reachable_count < count / 10 || reachable_count > count - count / 10) {
    std::fprintf(stderr, "map_lookup: query mix is off (%zu reachable, %zu outside of %zu)\n",
                 reachable_count, outside_count, count);
    return 1;
  }

  const int repeats = 15;
  std::printf("# clock: %s\n", threadCpuTime() ? "thread CPU time (HWALL_BENCH_CPU_TIME=1)" : "wall (steady_clock)");
  volatile double sink = 0.0;
  const double single_ns = singleNs(lookup, q, margin_m, repeats);
  const double four_corner_ns = singleNs(four_corner, q, margin_m, repeats);
  const double naive_ns = minMeanNs(repeats, count, [&] {
    std::size_t reachable_sum = 0;
    double acc = 0.0;
    for (std::size_t n = 0; n < count; ++n) {
      double distance = 0.0;
      reachable_sum += naive.reachable(q.yaws[n], q.points[n], margin_m, &distance) ? 1u : 0u;
      acc += distance > 0.0 ? 0.0 : 1.0;
    }
    sink = sink + acc + static_cast<double>(reachable_sum);
  });
  const double batch_ns = minMeanNs(repeats, count, [&] {
    lookup.lookupBatch(q.yaws.data(), 1, q.points_xyz.data(), count, margin_m, batch_out);
    sink = sink + batch_reachable[count / 2];
  });

  std::printf("# synthetic two-ball map: queries: %zu (interpolated %zu reachable, four-corner %zu), "
              "repeats: %d, cells: %zu, cell pieces: interpolated %zu (%d slots), four-corner %zu (%d slots)\n",
              count, reachable_count, four_corner_count, repeats, lookup.cellBegin().size() - 1,
              lookup.cellPieces().size(), lookup.paddedSlots(), four_corner.cellPieces().size(),
              four_corner.paddedSlots());
  printPieceCounts("two-ball map", lookup);
  std::printf("lookup_single_ns: %.2f\n", single_ns);
  std::printf("lookup_single_four_corner_ns: %.2f\n", four_corner_ns);
  std::printf("lookup_single_naive_ns: %.2f\n", naive_ns);
  std::printf("lookup_batch_reachable_ns: %.2f\n", batch_ns);
  std::printf("speedup_vs_naive: %.2f\n", naive_ns / single_ns);

  // The same map refined 5 x 5 where its cells' topology changes (format version 2), the same
  // queries: the refined cells' sub-cell step on the hot path.
  {
    const MapData refined_map = refinedBenchMap(balls, 5);
    const ReachabilityLookup refined(refined_map);
    std::size_t refined_count = 0;
    for (std::size_t n = 0; n < count; ++n) {
      const LookupResult r = refined.lookup(q.yaws[n], q.points[n], margin_m);
      bool in_a_ball = false;
      for (const Ball& ball : balls) in_a_ball = in_a_ball || (q.points[n] - ball.center_m).norm() <= ball.radius_m;
      if (r.reachable && !in_a_ball && !four_corner.lookup(q.yaws[n], q.points[n], margin_m).reachable) {
        std::fprintf(stderr, "map_lookup: the refined map claims query %zu outside both balls: not timing it\n", n);
        return 1;
      }
      refined_count += r.reachable ? 1 : 0;
    }
    std::printf("# refined two-ball map: %zu of %zu cells refined 5 x 5, %zu reachable (unrefined %zu)\n",
                refined_map.refinement.cells.size(), refined_map.cell_count(), refined_count, reachable_count);
    printPieceCounts("refined two-ball map", refined);
    std::printf("lookup_single_refined_ns: %.2f\n", singleNs(refined, q, margin_m, repeats));
  }

  // The shipped roll-fixed map, if present: real cells (collision cuts, holes, more pieces).
  const std::string shipped = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
  if (std::FILE* f = std::fopen(shipped.c_str(), "rb")) {
    std::fclose(f);
    const MapData real = hwall::map::readMapFile(shipped);
    const ReachabilityLookup real_lookup(real);
    const ReachabilityLookup real_four_corner(real, LookupRule::kFourCorner);
    const Queries rq = randomQueries(real_lookup, count, -0.9, 0.9, 43);
    std::size_t real_new = 0, real_old = 0;
    for (std::size_t n = 0; n < count; ++n) {
      const bool a = real_lookup.lookup(rq.yaws[n], rq.points[n]).reachable;
      const bool b = real_four_corner.lookup(rq.yaws[n], rq.points[n]).reachable;
      real_new += a ? 1 : 0;
      real_old += b ? 1 : 0;
    }
    const double real_margin = real.lookup_margin_m;
    std::printf("# shipped map %s: %zu queries (interpolated %zu reachable, four-corner %zu), cell pieces: "
                "interpolated %zu (%d slots), four-corner %zu (%d slots)\n",
                "maps/iiwa7_board_roll_fixed.hwmap", count, real_new, real_old,
                real_lookup.cellPieces().size(), real_lookup.paddedSlots(),
                real_four_corner.cellPieces().size(), real_four_corner.paddedSlots());
    std::printf("lookup_single_shipped_ns: %.2f\n", singleNs(real_lookup, rq, real_margin, repeats));
    std::printf("lookup_single_shipped_four_corner_ns: %.2f\n",
                singleNs(real_four_corner, rq, real_margin, repeats));
  } else {
    std::printf("# shipped map %s not found: no shipped-map figures\n", shipped.c_str());
  }

  // A refined map given on the command line (hwall map refine's output): its lookup beside
  // the same map without its refinement section, on the same queries.
  if (argc > 1) {
    const MapData refined_real = hwall::map::readMapFile(argv[1]);
    MapData base_real = refined_real;
    base_real.refinement = hwall::map::MapRefinement{};
    base_real.format_version = hwall::map::kMapFormatVersion;
    const ReachabilityLookup refined_lookup(refined_real);
    const ReachabilityLookup base_lookup(base_real);
    const Queries rq = randomQueries(base_lookup, count, -0.9, 0.9, 44);
    std::printf("# refined map %s: %zu refined cells of %zu\n", argv[1], refined_real.refinement.cells.size(),
                refined_real.cell_count());
    printPieceCounts("refined map", refined_lookup);
    printPieceCounts("its base", base_lookup);
    std::printf("lookup_single_refined_map_ns: %.2f\n", singleNs(refined_lookup, rq, refined_real.lookup_margin_m, repeats));
    std::printf("lookup_single_refined_map_base_ns: %.2f\n", singleNs(base_lookup, rq, base_real.lookup_margin_m, repeats));
  }
  return 0;
}
