// Conservative reachability lookup in a per-plane map (MapData), in tens of nanoseconds.
//
// The question: can the panel centre be placed at p_BasePanel with the board facing a
// vertical wall of yaw wall_yaw_rad? The answer is conservative: a false "reachable"
// would send the board where the arm cannot go, a false "unreachable" only loses a little
// workspace, so every doubt answers "unreachable".
//
// Semantics, step by step (the tests check each):
//
// 1. Input. A wall yaw (rad, any finite real value; yaw = atan2(n_y, n_x) of the wall's
//    outward normal, which is the board's normal) and a point p_BasePanel (m, in the map's
//    base frame, MapData::robot.base_frame). Or a panel pose X_BasePanel whose z axis is the
//    board normal: its yaw is atan2(n_y, n_x), and a normal that is not horizontal within
//    kNormalHorizontalTolerance (|n_z| and |1 - |n||) is invalid input, since the map only
//    holds vertical walls. The pose's roll about its normal is not looked at: the map says
//    where the panel centre can go with that normal; on a roll-fixed map (roll_free false)
//    the robot places it with the map's roll (panel x axis horizontal). A NaN or inf
//    anywhere in the input, or a margin that is negative or not finite, gives
//    kInvalidInput (unreachable, sample_index -1, the doubles NaN).
//
// 2. Snapping. The wall yaw snaps to the nearest yaw sample g_i by wrapped angular distance
//    |wrap(g_i - wall_yaw)|, wrap into (-pi, pi] (hwall/geometry/angles.hpp), so samples
//    {-170, 175} deg snap a query of -179 deg to 175 (6 deg away across the wrap, not 9).
//    When the two nearest samples are at equal computed distance, the lower index wins.
//    (A table over the circle answers most yaws in one load; near a region boundary, or if
//    two samples lie within 1e-9 rad, the distances are compared. Same answer either way.)
//    redirection_rad = wrap(g_i - wall_yaw), in (-pi, pi]: the rotation about world z to
//    apply to the virtual scene (the avatar) so that the virtual wall's normal turns into
//    the sample's normal n_i; the physical board is then placed with normal n_i.
//
// 3. Plane coordinates, on the snapped sample: n_i = (cos g, sin g, 0),
//    t_i = (-sin g, cos g, 0); d = n_i . p, s = t_i . p, z = p.z. The point p itself is
//    not rotated: the map is asked about the board at p with normal n_i.
//
// 4. Grid. If d is outside [d_grid.node(0), d_grid.last()] or z outside
//    [z_grid.node(0), z_grid.last()] the answer is kOutsideGrid (unreachable): the map knows
//    nothing there. Otherwise the query is in cell (j, k) between d nodes j, j+1 and z nodes
//    k, k+1 (a query on the last node uses the last cell).
//
// 5. Rule. Two rules (LookupRule); the default is kInterpolated.
//    kFourCorner (the rule before issue 12, kept as the baseline): reachable only if s lies
//    in the intervals of ALL FOUR corner nodes (i, j|j+1, k|k+1), each interval shrunk by
//    margin_m at both ends ([lo + margin, hi - margin]; an interval shorter than 2 margin
//    vanishes). The constructor intersects the four corners' interval sets of each cell once
//    (pieces [max lo, min hi] of every choice of overlapping intervals, kept apart, not
//    merged); shrinking each piece by the margin at query time gives exactly the rule, for
//    any margin: [a + m, b - m] and [c + m, e - m] intersect in [max(a, c) + m, min(b, e) - m].
//    kInterpolated (issue 12): the interval ends interpolated between the nodes. In each
//    cell the corners' intervals are grouped into components (intervals of different
//    corners that overlap belong together); a component with an interval at every corner
//    claims, at the cell coordinates u = (d - d_j) / h_d, v = (z - z_k) / h_z,
//        s in [B_lo(u, v) + mu_lo, B_hi(u, v) - mu_hi]
//    minus every corner's gaps between the component's intervals, each end shrunk by
//    margin_m like an interval's. B is the bilinear interpolation of the corners' outer ends
//    of the component, mu the interpolation margin kCurvatureSafetyFactor (D_d + D_z) / 8,
//    D the largest inward second difference of that end on the cell's 4 x 4 stencil along
//    d and along z (node values beyond the cell; inward: lo concave, hi convex), measured
//    from the map at construction. An end is not interpolated, and takes the four-corner end
//    instead (L4 = the largest corner lo, H4 = the smallest corner hi), when the corners'
//    end intervals do not overlap pairwise (not the same piece's end at all four corners),
//    when a stencil node beyond the cell merges the component with another one or its end
//    interval misses the corner's, when an axis has no stencil sample, or when the second
//    differences at the two corners of a row have opposite signs and both exceed
//    kStepSecondDifferenceFraction x the spacing, or only one exists and bends inward by
//    more (a step, e.g. where a collision cut begins between nodes). A component missing
//    at some corner claims nothing.
//    Refined cells (MapData::refinement, format version 2): the cell is cut into r x r
//    sub-cells whose nodes are the corners and the stored sub-lines, and the same rule
//    answers in the sub-cell holding the query, at its own coordinates, from the patch's
//    nodes (the stencil of step 5 stays inside the patch).
//    What this guarantees (the argument: docs/map_format.md, "The lookup between nodes"):
//    an interpolated end is safe when its curvature inside the cell is at most
//    kCurvatureSafetyFactor times its stencil estimate and holes between nodes are no wider
//    than at the corners; an end that is not interpolated needs the four-corner rule's
//    assumption. A neck narrower mid-cell than at every corner (e.g. between two balls) is
//    seen by neither rule: the builder's grid spacing and lookup margin must cover it.
//
// 6. boundary_distance_m: the signed distance along s (the plane's horizontal only, not a
//    3-D distance) to the nearest end of the cell's shrunk set: >= 0 exactly when
//    reachable (the distance to the nearer end of the piece holding s), < 0 when s is
//    outside every piece (minus the distance to the nearest piece end), -inf when the
//    cell's shrunk set is empty, the query is outside the grid or the input is invalid.
//    Invariant: reachable == (boundary_distance_m >= 0) == (status == kReachable).
//
// Cost: no allocation and no exceptions in the lookups; one snap-table and one cell read
// per query, and no branch that depends on the answer, only on rare cases (outside the
// grid, a yaw near a snap boundary). Random queries defeat a branch predictor; a benchmark
// that repeats a few thousand queries hides that, so bench/map_lookup.cpp uses a million.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hwall/map/map_data.hpp"

namespace hwall::map {

enum class LookupStatus : std::uint8_t {
  kReachable = 0,    // s inside the cell's claim (step 5), shrunk by the margin
  kUnreachable = 1,  // in the grid, but outside (or the cell has no reachable s)
  kOutsideGrid = 2,  // d or z outside the grid's node range: unknown, so unreachable
  kInvalidInput = 3  // NaN/inf input, negative margin, or a pose normal not horizontal
};

const char* toString(LookupStatus status) noexcept;

// Which claim a cell makes between its nodes (step 5).
enum class LookupRule : std::uint8_t {
  kInterpolated = 0,  // interval ends interpolated with a curvature margin (issue 12)
  kFourCorner = 1     // s inside all four corner nodes' intervals (the rule before)
};

const char* toString(LookupRule rule) noexcept;

// One claim of a cell (step 5) at cell coordinates (u, v) in [0, 1]^2:
//   lo(u, v) = max(lo_const_m, b0 + b1 u + b2 v + b3 u v) with b = lo_bilinear_m,
//   hi(u, v) = min(hi_const_m, ...hi_bilinear_m...),
// reachable when lo + margin <= s <= hi - margin. An end that is not interpolated has
// bilinear (-inf, 0, 0, 0) for lo, (+inf, 0, 0, 0) for hi; the constant is a gap's edge, the
// four-corner end, or -inf / +inf when there is none. A cell's pieces are in increasing s
// and disjoint at every (u, v).
struct CellPiece {
  double lo_const_m = 0.0;
  std::array<double, 4> lo_bilinear_m{};
  double hi_const_m = 0.0;
  std::array<double, 4> hi_bilinear_m{};
};

struct LookupResult {
  LookupStatus status = LookupStatus::kInvalidInput;
  bool reachable = false;
  std::int32_t sample_index = -1;  // snapped yaw sample i, -1 on invalid input
  double sample_yaw_rad = 0.0;     // g_i
  double redirection_rad = 0.0;    // wrap(g_i - wall_yaw): turn the avatar by this about z
  double d_m = 0.0;                // n_i . p
  double s_m = 0.0;                // t_i . p
  double z_m = 0.0;                // p.z
  double boundary_distance_m = 0.0;  // see 6. above; >= 0 exactly when reachable
};

// Nearest yaw sample of a wall yaw (step 2 above).
struct SnapResult {
  std::int32_t sample_index = -1;  // -1 if the yaw is not finite
  double sample_yaw_rad = 0.0;
  double redirection_rad = 0.0;
};

// Structure-of-arrays outputs of the batch lookups. Each pointer is either null (that
// field is not written) or points at `count` elements.
struct LookupBatchOutput {
  std::uint8_t* status = nullptr;     // static_cast<uint8_t>(LookupStatus)
  std::uint8_t* reachable = nullptr;  // 0 or 1
  std::int32_t* sample_index = nullptr;
  double* sample_yaw_rad = nullptr;
  double* redirection_rad = nullptr;
  double* d_m = nullptr;
  double* s_m = nullptr;
  double* z_m = nullptr;
  double* boundary_distance_m = nullptr;
};

class ReachabilityLookup {
 public:
  // Horizontal tolerance of a pose's normal (see 1. above): the normal may tilt by about
  // 1e-6 rad (rounding in a rotation built from a scene), not more.
  static constexpr double kNormalHorizontalTolerance = 1e-6;

  // The interpolated rule's constants (step 5; docs/map_format.md, "The lookup between
  // nodes"): the curvature inside a cell may be this many times its stencil estimate...
  static constexpr double kCurvatureSafetyFactor = 4.0;
  // ...and second differences of opposite sign, both above this fraction of the grid
  // spacing, at the two nodes of a row mark a step (no interpolation of that end).
  static constexpr double kStepSecondDifferenceFraction = 0.2;

  // Validates the map (map_file.hpp's validateMapData: throws MapFileError naming the
  // problem) and precomputes every cell's claims under `rule`.
  explicit ReachabilityLookup(MapData map, LookupRule rule = LookupRule::kInterpolated);

  LookupRule rule() const noexcept { return rule_; }

  const MapData& map() const noexcept { return map_; }
  // The margin the lookups without a margin argument use: the map's lookup_margin_m.
  double defaultMarginM() const noexcept { return map_.lookup_margin_m; }

  SnapResult snap(double wall_yaw_rad) const noexcept;

  LookupResult lookup(double wall_yaw_rad, const Eigen::Vector3d& p_BasePanel,
                      double margin_m) const noexcept;
  LookupResult lookup(double wall_yaw_rad, const Eigen::Vector3d& p_BasePanel) const noexcept {
    return lookup(wall_yaw_rad, p_BasePanel, defaultMarginM());
  }
  // Pose variant: the yaw comes from X_BasePanel's z axis, the point from its translation.
  LookupResult lookup(const Eigen::Isometry3d& X_BasePanel, double margin_m) const noexcept;
  LookupResult lookup(const Eigen::Isometry3d& X_BasePanel) const noexcept {
    return lookup(X_BasePanel, defaultMarginM());
  }

  // Batch over raw arrays (the Python binding's path). Query q has yaw
  // wall_yaw_rad[q * wall_yaw_stride] (stride 0: one yaw for all queries) and point
  // (p_BasePanel_xyz[3q], [3q+1], [3q+2]).
  void lookupBatch(const double* wall_yaw_rad, std::size_t wall_yaw_stride,
                   const double* p_BasePanel_xyz, std::size_t count, double margin_m,
                   const LookupBatchOutput& out) const noexcept;
  // Poses as row-major 4x4 homogeneous matrices, 16 doubles each; a bottom row other than
  // (0, 0, 0, 1) (within kNormalHorizontalTolerance) is invalid input.
  void lookupPoseBatch(const double* X_BasePanel_rowmajor, std::size_t count, double margin_m,
                       const LookupBatchOutput& out) const noexcept;
  void snapBatch(const double* wall_yaw_rad, std::size_t count, std::int32_t* sample_index,
                 double* sample_yaw_rad, double* redirection_rad) const noexcept;

  // The precomputed cell claims, for tests and plots: cell (i, j, k) with j < cellCountD(),
  // k < cellCountZ() holds pieces [cellBegin(c), cellBegin(c + 1)) of cellPieces();
  // cellIntervals() holds their constant parts (lo_const_m, hi_const_m) as pairs, which for
  // kFourCorner are the whole claims.
  std::int32_t cellCountD() const noexcept { return cells_d_; }
  std::int32_t cellCountZ() const noexcept { return cells_z_; }
  std::size_t cellIndex(std::size_t i, std::int32_t j, std::int32_t k) const noexcept {
    return (i * static_cast<std::size_t>(cells_d_) + static_cast<std::size_t>(j)) *
               static_cast<std::size_t>(cells_z_) +
           static_cast<std::size_t>(k);
  }
  const std::vector<std::uint32_t>& cellBegin() const noexcept { return cell_begin_; }
  const std::vector<double>& cellIntervals() const noexcept { return cell_intervals_m_; }
  const std::vector<CellPiece>& cellPieces() const noexcept { return cell_pieces_; }
  // With a refinement (MapData::refinement), cellBegin() continues after the base cells with
  // the refined cells' sub-cells: refined cell c (its position in refinement.cells) has
  // sub-cell (a, b) at refinedSubCellIndex(c, a, b); the base cell's own entry is then unused.
  std::size_t refinedSubCellIndex(std::size_t c, std::int32_t a, std::int32_t b) const noexcept {
    return base_cell_count_ + (c * static_cast<std::size_t>(refine_r_) + static_cast<std::size_t>(a)) *
                                  static_cast<std::size_t>(refine_r_) +
           static_cast<std::size_t>(b);
  }
  // Pieces a lookup reads per query (the map's largest piece count per cell, at most
  // kMaxPaddedSlots: a fixed-length window over the cell's pieces, those beyond the cell
  // masked); 0 when some cell has more, and the lookups loop over each cell's own count.
  std::int32_t paddedSlots() const noexcept { return padded_slots_; }
  static constexpr std::int32_t kMaxPaddedSlots = 4;

 private:
  // The whole lookup on unpacked inputs; defined always-inline in the .cpp, so that the
  // batch loops inline it (and drop the fields they do not store).
  LookupResult lookupImpl(double wall_yaw_rad, double px, double py, double pz,
                          double margin_m) const noexcept;
  SnapResult snapImpl(double wall_yaw_rad) const noexcept;  // finite yaw only

  MapData map_;
  LookupRule rule_ = LookupRule::kInterpolated;
  std::vector<double> cos_yaw_;  // cos g_i, sin g_i: no trigonometry per query
  std::vector<double> sin_yaw_;
  // Snap table: the circle cut into kSnapBins equal bins; a bin well inside one sample's
  // region holds that sample's index, a bin near a region boundary -1 (those queries take
  // the exact comparison). Same answers as the comparison, in one load for most queries.
  static constexpr std::int32_t kSnapBins = 4096;
  std::vector<std::int16_t> snap_bins_;
  std::int32_t cells_d_ = 0;
  std::int32_t cells_z_ = 0;
  double d_first_m_ = 0.0, d_last_m_ = 0.0, d_inv_spacing_ = 0.0;
  double z_first_m_ = 0.0, z_last_m_ = 0.0, z_inv_spacing_ = 0.0;
  std::vector<std::uint32_t> cell_begin_;  // size cell count + 1
  std::vector<double> cell_intervals_m_;   // pairs [lo_const, hi_const]
  std::vector<CellPiece> cell_pieces_;
  // The same pieces, kSlotDoubles doubles each (lo_const, lo_bilinear[4], hi_const,
  // hi_bilinear[4]), cell after cell, then padded_slots_ pieces that claim nothing. A
  // query reads padded_slots_ of them from its cell's first and masks those beyond its cell:
  // a loop of the same length for every cell, no data-dependent branch for the branch
  // predictor to miss, and no padding per cell.
  std::vector<double> cell_pieces_flat_m_;
  static constexpr std::size_t kSlotDoubles = 10;
  std::int32_t padded_slots_ = 0;
  // Refinement (format version 2): per base cell, its index among the map's refined cells
  // (-1: not refined); refined cell c's sub-cell (a, b) is table cell
  // base_cell_count_ + (c r + a) r + b.
  std::vector<std::int32_t> refined_slot_;
  std::int32_t refine_r_ = 0;
  std::size_t base_cell_count_ = 0;
};

}  // namespace hwall::map
