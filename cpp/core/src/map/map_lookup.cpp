#include "hwall/map/map_lookup.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"
#include "map_lookup_cells.hpp"

#if defined(__GNUC__)
#define HWALL_LOOKUP_INLINE __attribute__((always_inline)) inline
#else
#define HWALL_LOOKUP_INLINE inline
#endif

namespace hwall::map {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Samples up to this count are snapped by counting (branch-free, vectorisable); more by
// binary search. Maps have a handful of samples (7 in the paper).
constexpr std::size_t kLinearSnapMaxSamples = 16;

// The snap table is used only when neighbouring samples are at least this far apart; a
// nanoradian is far above rounding (1e-15) and far below any sensible sample spacing.
constexpr double kMinTableSampleGapRad = 1e-9;

std::vector<std::int16_t> snapTable(const std::vector<double>& yaw_samples_rad,
                                    std::int32_t bin_count);

LookupResult invalidResult() noexcept {
  LookupResult result;
  result.status = LookupStatus::kInvalidInput;
  result.reachable = false;
  result.sample_index = -1;
  result.sample_yaw_rad = kNaN;
  result.redirection_rad = kNaN;
  result.d_m = kNaN;
  result.s_m = kNaN;
  result.z_m = kNaN;
  result.boundary_distance_m = -kInf;
  return result;
}

// A piece that claims nothing under any margin (the table's end, where a query's window
// reaches past the last piece).
CellPiece emptyPiece() noexcept {
  CellPiece piece;
  piece.lo_const_m = kInf;
  piece.lo_bilinear_m = {-kInf, 0.0, 0.0, 0.0};
  piece.hi_const_m = -kInf;
  piece.hi_bilinear_m = {kInf, 0.0, 0.0, 0.0};
  return piece;
}

// The hot-path layout of a piece: lo_const, lo_bilinear[4], hi_const, hi_bilinear[4].
void appendSlot(const CellPiece& piece, std::vector<double>& out) {
  out.push_back(piece.lo_const_m);
  out.insert(out.end(), piece.lo_bilinear_m.begin(), piece.lo_bilinear_m.end());
  out.push_back(piece.hi_const_m);
  out.insert(out.end(), piece.hi_bilinear_m.begin(), piece.hi_bilinear_m.end());
}

inline void writeResult(const LookupBatchOutput& out, std::size_t q, const LookupResult& r) noexcept {
  if (out.status != nullptr) out.status[q] = static_cast<std::uint8_t>(r.status);
  if (out.reachable != nullptr) out.reachable[q] = r.reachable ? 1 : 0;
  if (out.sample_index != nullptr) out.sample_index[q] = r.sample_index;
  if (out.sample_yaw_rad != nullptr) out.sample_yaw_rad[q] = r.sample_yaw_rad;
  if (out.redirection_rad != nullptr) out.redirection_rad[q] = r.redirection_rad;
  if (out.d_m != nullptr) out.d_m[q] = r.d_m;
  if (out.s_m != nullptr) out.s_m[q] = r.s_m;
  if (out.z_m != nullptr) out.z_m[q] = r.z_m;
  if (out.boundary_distance_m != nullptr) out.boundary_distance_m[q] = r.boundary_distance_m;
}

bool onlyReachableWanted(const LookupBatchOutput& out) noexcept {
  return out.reachable != nullptr && out.status == nullptr && out.sample_index == nullptr &&
         out.sample_yaw_rad == nullptr && out.redirection_rad == nullptr && out.d_m == nullptr &&
         out.s_m == nullptr && out.z_m == nullptr && out.boundary_distance_m == nullptr;
}

}  // namespace

const char* toString(LookupStatus status) noexcept {
  switch (status) {
    case LookupStatus::kReachable:
      return "reachable";
    case LookupStatus::kUnreachable:
      return "unreachable";
    case LookupStatus::kOutsideGrid:
      return "outside_grid";
    case LookupStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

const char* toString(LookupRule rule) noexcept {
  switch (rule) {
    case LookupRule::kInterpolated:
      return "interpolated";
    case LookupRule::kFourCorner:
      return "four_corner";
  }
  return "unknown";
}

ReachabilityLookup::ReachabilityLookup(MapData map, LookupRule rule)
    : map_(std::move(map)), rule_(rule) {
  if (rule_ != LookupRule::kInterpolated && rule_ != LookupRule::kFourCorner) {
    throw std::invalid_argument("ReachabilityLookup: unknown LookupRule " +
                                std::to_string(static_cast<int>(rule_)) +
                                "; use kInterpolated or kFourCorner");
  }
  validateMapData(map_);

  const std::size_t sample_count = map_.orientation_count();
  cos_yaw_.resize(sample_count);
  sin_yaw_.resize(sample_count);
  for (std::size_t i = 0; i < sample_count; ++i) {
    cos_yaw_[i] = std::cos(map_.yaw_samples_rad[i]);
    sin_yaw_[i] = std::sin(map_.yaw_samples_rad[i]);
  }

  snap_bins_ = snapTable(map_.yaw_samples_rad, kSnapBins);

  const Grid1D& dg = map_.d_grid;
  const Grid1D& zg = map_.z_grid;
  cells_d_ = std::max<std::int32_t>(dg.count - 1, 1);
  cells_z_ = std::max<std::int32_t>(zg.count - 1, 1);
  d_first_m_ = dg.node(0);
  d_last_m_ = dg.last();
  // A one-node grid has one degenerate cell: scale 0 puts every in-range query in cell 0.
  d_inv_spacing_ = dg.count >= 2 ? 1.0 / dg.spacing_m : 0.0;
  z_first_m_ = zg.node(0);
  z_last_m_ = zg.last();
  z_inv_spacing_ = zg.count >= 2 ? 1.0 / zg.spacing_m : 0.0;

  const std::size_t cell_count =
      sample_count * static_cast<std::size_t>(cells_d_) * static_cast<std::size_t>(cells_z_);
  cell_begin_.clear();
  cell_begin_.reserve(cell_count + 1);
  cell_begin_.push_back(0);
  cell_intervals_m_.clear();
  cell_pieces_.clear();
  cell_pieces_flat_m_.clear();

  for (std::size_t i = 0; i < sample_count; ++i) {
    for (std::int32_t j = 0; j < cells_d_; ++j) {
      const std::int32_t j1 = std::min(j + 1, dg.count - 1);
      for (std::int32_t k = 0; k < cells_z_; ++k) {
        const std::int32_t k1 = std::min(k + 1, zg.count - 1);
        detail::appendCellPieces(map_, i, j, j1, k, k1, rule_, cell_pieces_);
        const std::size_t pieces = cell_pieces_.size();
        if (pieces > std::numeric_limits<std::uint32_t>::max()) {
          throw std::length_error(
              "ReachabilityLookup: more than 2^32 cell pieces; the map is too large for "
              "32-bit cell offsets");
        }
        cell_begin_.push_back(static_cast<std::uint32_t>(pieces));
      }
    }
  }
  // Refined cells (format version 2): each becomes an r x r patch of sub-cells whose nodes
  // are the cell's corners and its stored sub-lines; the same rule answers in each sub-cell,
  // from the patch's nodes only (its stencil does not reach beyond the patch). The sub-cells
  // follow the base cells in the cell table.
  refined_slot_.assign(cell_count, -1);
  base_cell_count_ = cell_count;
  const MapRefinement& refinement = map_.refinement;
  // 0 without refined cells: the lookup then skips the refinement step altogether.
  refine_r_ = refinement.cells.empty() || dg.count < 2 || zg.count < 2 ? 0 : refinement.subdivisions;
  if (!refinement.cells.empty() && dg.count >= 2 && zg.count >= 2) {
    const std::int32_t r = refinement.subdivisions;
    const std::size_t per_cell = refinement.linesPerCell();
    MapData patch;
    patch.yaw_samples_rad = {0.0};
    patch.d_grid = Grid1D{0.0, dg.spacing_m / r, r + 1};
    patch.z_grid = Grid1D{0.0, zg.spacing_m / r, r + 1};
    for (std::size_t c = 0; c < refinement.cells.size(); ++c) {
      const std::size_t cell = refinement.cells[c];
      refined_slot_[cell] = static_cast<std::int32_t>(c);
      const std::size_t i = cell / (static_cast<std::size_t>(cells_d_) * cells_z_);
      const auto j = static_cast<std::int32_t>((cell / cells_z_) % cells_d_);
      const auto k = static_cast<std::int32_t>(cell % cells_z_);
      patch.node_begin.assign(1, 0);
      patch.intervals_m.clear();
      for (std::int32_t a = 0; a <= r; ++a) {
        for (std::int32_t b = 0; b <= r; ++b) {
          const std::int32_t slot = MapRefinement::subLineSlot(a, b, r);
          const double* begin;
          const double* end;
          if (slot < 0) {
            const std::size_t node = map_.node_index(i, j + (a == r ? 1 : 0), k + (b == r ? 1 : 0));
            begin = map_.intervals_m.data() + 2 * map_.node_begin[node];
            end = map_.intervals_m.data() + 2 * map_.node_begin[node + 1];
          } else {
            const std::size_t line = c * per_cell + static_cast<std::size_t>(slot);
            begin = refinement.intervals_m.data() + 2 * refinement.line_begin[line];
            end = refinement.intervals_m.data() + 2 * refinement.line_begin[line + 1];
          }
          patch.intervals_m.insert(patch.intervals_m.end(), begin, end);
          patch.node_begin.push_back(static_cast<std::uint32_t>(patch.intervals_m.size() / 2));
        }
      }
      for (std::int32_t a = 0; a < r; ++a) {
        for (std::int32_t b = 0; b < r; ++b) {
          detail::appendCellPieces(patch, 0, a, a + 1, b, b + 1, rule_, cell_pieces_);
          if (cell_pieces_.size() > std::numeric_limits<std::uint32_t>::max()) {
            throw std::length_error("ReachabilityLookup: more than 2^32 cell pieces");
          }
          cell_begin_.push_back(static_cast<std::uint32_t>(cell_pieces_.size()));
        }
      }
    }
  }
  const std::size_t table_cells = cell_begin_.size() - 1;
  cell_intervals_m_.reserve(2 * cell_pieces_.size());
  cell_pieces_flat_m_.reserve(kSlotDoubles * (cell_pieces_.size() + kMaxPaddedSlots));
  for (const CellPiece& piece : cell_pieces_) {
    cell_intervals_m_.push_back(piece.lo_const_m);
    cell_intervals_m_.push_back(piece.hi_const_m);
    appendSlot(piece, cell_pieces_flat_m_);
  }

  std::uint32_t most_pieces = 0;
  for (std::size_t c = 0; c < table_cells; ++c) {
    most_pieces = std::max(most_pieces, cell_begin_[c + 1] - cell_begin_[c]);
  }
  padded_slots_ = most_pieces <= static_cast<std::uint32_t>(kMaxPaddedSlots)
                      ? std::max<std::int32_t>(static_cast<std::int32_t>(most_pieces), 1)
                      : 0;
  // The window a query reads starts at its cell's first piece (for a cell without pieces,
  // the next cell's first, or the end) and is padded_slots_ pieces long, so it may reach past
  // the last piece: that many pieces that claim nothing follow.
  for (std::int32_t m = 0; m < padded_slots_; ++m) {
    appendSlot(emptyPiece(), cell_pieces_flat_m_);
  }
}

namespace {

// wrapToPi of a difference of two angles in (-pi, pi], so in (-2 pi, 2 pi), without a
// branch: one conditional turn either way. Both turns are exact there (Sterbenz), so this
// equals geometry::wrapToPi bit for bit.
inline double wrapDifference(double difference_rad) noexcept {
  using geometry::kPi;
  using geometry::kTwoPi;
  difference_rad -= kTwoPi * static_cast<double>(difference_rad > kPi);
  difference_rad += kTwoPi * static_cast<double>(difference_rad <= -kPi);
  return difference_rad;
}

// The snap of a finite yaw (step 2 of the header). Inlined into the lookups. Which sample
// wins is as random as the queries, so every choice below is arithmetic, not a branch.
inline SnapResult snapFinite(const std::vector<double>& yaw_samples_rad,
                             double wall_yaw_rad) noexcept {
  const double query_rad = geometry::wrapToPi(wall_yaw_rad);
  const std::size_t n = yaw_samples_rad.size();
  const double* g = yaw_samples_rad.data();
  std::size_t upper = 0;  // index of the first sample >= query (n if none)
  if (n <= kLinearSnapMaxSamples) {
    for (std::size_t i = 0; i < n; ++i) {
      upper += static_cast<std::size_t>(g[i] < query_rad);
    }
  } else {
    upper = static_cast<std::size_t>(std::lower_bound(g, g + n, query_rad) - g);
  }
  // The nearest sample on the circle is one of the two that bracket the query, cyclically:
  // hi = upper mod n, lo = (upper - 1) mod n.
  const std::size_t hi = upper * static_cast<std::size_t>(upper != n);
  const std::size_t lo = upper - 1 + n * static_cast<std::size_t>(upper == 0);
  const double dist_hi = std::fabs(wrapDifference(g[hi] - query_rad));
  const double dist_lo = std::fabs(wrapDifference(g[lo] - query_rad));
  // The nearer one; on a tie the lower index.
  const std::size_t take_lo = static_cast<std::size_t>(dist_lo < dist_hi) |
                              (static_cast<std::size_t>(dist_lo == dist_hi) &
                               static_cast<std::size_t>(lo < hi));
  const std::size_t best = hi + take_lo * (lo - hi);  // unsigned wrap-around gives lo exactly
  SnapResult snap;
  snap.sample_index = static_cast<std::int32_t>(best);
  snap.sample_yaw_rad = g[best];
  snap.redirection_rad = wrapDifference(g[best] - query_rad);
  return snap;
}

inline std::int32_t snapBin(double query_rad, std::int32_t bin_count) noexcept {
  // query in (-pi, pi]: (query + pi) in [0, 2 pi]; pi itself lands in the last bin.
  const auto bin = static_cast<std::int32_t>((query_rad + geometry::kPi) *
                                             (static_cast<double>(bin_count) / geometry::kTwoPi));
  return bin < bin_count ? bin : bin_count - 1;
}

// The snap table (see map_lookup.hpp). A bin is marked -1 if a region boundary (the
// midpoint between two neighbouring samples) falls in it or in the two bins either side, so
// every other bin lies at least a bin width (1.5 mrad) inside one region: far more than
// any rounding in computing boundaries or bins, so its entry is the exact comparison's
// answer for every yaw in it.
std::vector<std::int16_t> snapTable(const std::vector<double>& yaw_samples_rad,
                                    std::int32_t bin_count) {
  const std::size_t n = yaw_samples_rad.size();
  if (n > static_cast<std::size_t>(std::numeric_limits<std::int16_t>::max())) {
    throw std::length_error("ReachabilityLookup: more than 32767 yaw samples");
  }
  std::vector<std::int16_t> table(static_cast<std::size_t>(bin_count), -1);
  std::vector<char> near_boundary(static_cast<std::size_t>(bin_count), 0);
  if (n >= 2) {
    for (std::size_t i = 0; i < n; ++i) {
      const double a = yaw_samples_rad[i];
      const double b = yaw_samples_rad[(i + 1) % n];
      const double gap = i + 1 < n ? b - a : b - a + geometry::kTwoPi;  // > 0
      if (gap < kMinTableSampleGapRad) {
        // Two samples (nearly) coincide: which is nearer is decided by rounding everywhere,
        // not only near a boundary. Leave every bin to the comparison.
        return table;
      }
      const std::int32_t bin = snapBin(geometry::wrapToPi(a + 0.5 * gap), bin_count);
      for (std::int32_t offset = -2; offset <= 2; ++offset) {
        near_boundary[static_cast<std::size_t>((bin + offset + bin_count) % bin_count)] = 1;
      }
    }
  }
  const double width = geometry::kTwoPi / static_cast<double>(bin_count);
  for (std::int32_t bin = 0; bin < bin_count; ++bin) {
    if (near_boundary[static_cast<std::size_t>(bin)] == 0) {
      const double centre = -geometry::kPi + (static_cast<double>(bin) + 0.5) * width;
      table[static_cast<std::size_t>(bin)] =
          static_cast<std::int16_t>(snapFinite(yaw_samples_rad, centre).sample_index);
    }
  }
  return table;
}

}  // namespace

HWALL_LOOKUP_INLINE SnapResult ReachabilityLookup::snapImpl(double wall_yaw_rad) const noexcept {
  const double query_rad = geometry::wrapToPi(wall_yaw_rad);
  const std::int16_t bin_sample = snap_bins_[static_cast<std::size_t>(snapBin(query_rad, kSnapBins))];
  if (bin_sample < 0) {
    return snapFinite(map_.yaw_samples_rad, query_rad);  // near a boundary: compare
  }
  const double g = map_.yaw_samples_rad[static_cast<std::size_t>(bin_sample)];
  SnapResult snap;
  snap.sample_index = bin_sample;
  snap.sample_yaw_rad = g;
  snap.redirection_rad = wrapDifference(g - query_rad);
  return snap;
}

SnapResult ReachabilityLookup::snap(double wall_yaw_rad) const noexcept {
  if (!std::isfinite(wall_yaw_rad)) {
    SnapResult invalid;
    invalid.sample_index = -1;
    invalid.sample_yaw_rad = kNaN;
    invalid.redirection_rad = kNaN;
    return invalid;
  }
  return snapImpl(wall_yaw_rad);
}

HWALL_LOOKUP_INLINE LookupResult ReachabilityLookup::lookupImpl(double wall_yaw_rad, double px,
                                                                double py, double pz,
                                                                double margin_m) const noexcept {
  if (!(std::isfinite(wall_yaw_rad) && std::isfinite(px) && std::isfinite(py) &&
        std::isfinite(pz) && std::isfinite(margin_m) && margin_m >= 0.0)) {
    return invalidResult();
  }

  const SnapResult snap = snapImpl(wall_yaw_rad);
  const std::size_t i = static_cast<std::size_t>(snap.sample_index);
  const double c = cos_yaw_[i];
  const double s = sin_yaw_[i];

  LookupResult result;
  result.sample_index = snap.sample_index;
  result.sample_yaw_rad = snap.sample_yaw_rad;
  result.redirection_rad = snap.redirection_rad;
  const double d_m = c * px + s * py;
  const double s_m = -s * px + c * py;
  result.d_m = d_m;
  result.s_m = s_m;
  result.z_m = pz;
  result.reachable = false;
  result.boundary_distance_m = -kInf;

  if (!(d_m >= d_first_m_ && d_m <= d_last_m_ && pz >= z_first_m_ && pz <= z_last_m_)) {
    result.status = LookupStatus::kOutsideGrid;
    return result;
  }
  // In range, so the scaled offsets are >= 0 and truncation is floor. Rounding can only
  // move a query sitting on a node into the neighbouring cell, which shares that node.
  const double d_cells = (d_m - d_first_m_) * d_inv_spacing_;
  const double z_cells = (pz - z_first_m_) * z_inv_spacing_;
  std::int32_t j = static_cast<std::int32_t>(d_cells);
  std::int32_t k = static_cast<std::int32_t>(z_cells);
  j = j < cells_d_ ? j : cells_d_ - 1;
  k = k < cells_z_ ? k : cells_z_ - 1;
  std::size_t cell = cellIndex(i, j, k);
  // Cell coordinates in [0, 1] (clamped against rounding at the cell's far edge).
  double u = std::min(std::max(d_cells - static_cast<double>(j), 0.0), 1.0);
  double v = std::min(std::max(z_cells - static_cast<double>(k), 0.0), 1.0);
  if (refine_r_ > 0) {
    // A map with refined cells (the same branch for every query of the map). In a refined
    // cell, the sub-cell (a, b) of its r x r patch with its own coordinates. Which cells are
    // refined is as random as the queries, so both cases run the same arithmetic and the
    // answer is a select, not a branch: an unrefined cell takes r = 1, where a = b = 0 and
    // u * 1 - 0, v * 1 - 0 are u, v exactly (the cell and its coordinates unchanged).
    const std::int32_t refined = refined_slot_[cell];
    const bool is_refined = refined >= 0;
    const std::int32_t r = is_refined ? refine_r_ : 1;
    const double ur = u * static_cast<double>(r);
    const double vr = v * static_cast<double>(r);
    std::int32_t a = static_cast<std::int32_t>(ur);
    std::int32_t b = static_cast<std::int32_t>(vr);
    a = a < r ? a : r - 1;
    b = b < r ? b : r - 1;
    u = std::min(std::max(ur - static_cast<double>(a), 0.0), 1.0);
    v = std::min(std::max(vr - static_cast<double>(b), 0.0), 1.0);
    const std::size_t sub_cell =
        base_cell_count_ + (static_cast<std::size_t>(is_refined ? refined : 0) * static_cast<std::size_t>(r) +
                            static_cast<std::size_t>(a)) * static_cast<std::size_t>(r) +
        static_cast<std::size_t>(b);
    cell = is_refined ? sub_cell : cell;
  }

  // For one piece [lo, hi] at (u, v), shrunk by the margin, min(s - lo, hi - s) is the
  // signed distance of step 6: >= 0 inside (to the nearer end), minus the distance to the
  // nearer end outside. Over disjoint pieces the answer is the largest of these; a piece
  // the margin erased (lo > hi) counts as -inf. Written with min/max and a select, so it
  // compiles without branches.
  // The cell's pieces are contiguous (cell_pieces_flat_m_ from cell_begin_[cell]); with
  // padded_slots_ > 0 every query reads a window of that many pieces, its cell's first and
  // then whatever follows (the next cells' pieces, or the trailing empty ones), and a piece
  // beyond its cell's count is masked to -inf: a loop of the same length for every cell, no
  // data-dependent branch, and a table no larger than the pieces themselves (padding every
  // cell to the largest count made the refined maps' tables several times larger, and a
  // query's cache misses with them).
  const std::uint32_t begin = cell_begin_[cell];
  const std::size_t own_count = cell_begin_[cell + 1] - begin;
  const double* pieces = cell_pieces_flat_m_.data() + kSlotDoubles * static_cast<std::size_t>(begin);
  const std::size_t piece_count = padded_slots_ > 0 ? static_cast<std::size_t>(padded_slots_) : own_count;
  const double uv = u * v;
  double signed_distance_m = -kInf;
  for (std::size_t m = 0; m < piece_count; ++m) {
    const double* p = pieces + kSlotDoubles * m;
    const double lo_interp = p[1] + p[2] * u + p[3] * v + p[4] * uv;
    const double hi_interp = p[6] + p[7] * u + p[8] * v + p[9] * uv;
    const double lo = std::max(p[0], lo_interp) + margin_m;
    const double hi = std::min(p[5], hi_interp) - margin_m;
    const double piece_distance_m = std::min(s_m - lo, hi - s_m);
    signed_distance_m = std::max(signed_distance_m, (m < own_count && lo <= hi) ? piece_distance_m : -kInf);
  }
  result.reachable = signed_distance_m >= 0.0;
  result.status = result.reachable ? LookupStatus::kReachable : LookupStatus::kUnreachable;
  result.boundary_distance_m = signed_distance_m;
  return result;
}

LookupResult ReachabilityLookup::lookup(double wall_yaw_rad, const Eigen::Vector3d& p_BasePanel,
                                        double margin_m) const noexcept {
  return lookupImpl(wall_yaw_rad, p_BasePanel.x(), p_BasePanel.y(), p_BasePanel.z(), margin_m);
}

namespace {

// Pose checks shared by the Isometry3d and the raw-matrix variants: the normal (z axis)
// must be a unit vector in the horizontal plane.
inline bool horizontalNormalYaw(double nx, double ny, double nz, double* yaw_rad) noexcept {
  const double tolerance = ReachabilityLookup::kNormalHorizontalTolerance;
  const double norm = std::sqrt(nx * nx + ny * ny + nz * nz);
  if (!(std::fabs(nz) <= tolerance && std::fabs(norm - 1.0) <= tolerance)) {
    return false;
  }
  *yaw_rad = std::atan2(ny, nx);
  return true;
}

}  // namespace

LookupResult ReachabilityLookup::lookup(const Eigen::Isometry3d& X_BasePanel,
                                        double margin_m) const noexcept {
  if (!X_BasePanel.matrix().allFinite()) {
    return invalidResult();
  }
  const auto normal = X_BasePanel.linear().col(2);
  double yaw_rad = 0.0;
  if (!horizontalNormalYaw(normal.x(), normal.y(), normal.z(), &yaw_rad)) {
    return invalidResult();
  }
  return lookup(yaw_rad, X_BasePanel.translation(), margin_m);
}

void ReachabilityLookup::lookupBatch(const double* wall_yaw_rad, std::size_t wall_yaw_stride,
                                     const double* p_BasePanel_xyz, std::size_t count,
                                     double margin_m, const LookupBatchOutput& out) const noexcept {
  if (onlyReachableWanted(out)) {
    // The common case (ReachabilityMap.reachable): one byte per query, no other stores.
    for (std::size_t q = 0; q < count; ++q) {
      const double* p = p_BasePanel_xyz + 3 * q;
      out.reachable[q] =
          lookupImpl(wall_yaw_rad[q * wall_yaw_stride], p[0], p[1], p[2], margin_m).reachable ? 1 : 0;
    }
    return;
  }
  for (std::size_t q = 0; q < count; ++q) {
    const double* p = p_BasePanel_xyz + 3 * q;
    writeResult(out, q, lookupImpl(wall_yaw_rad[q * wall_yaw_stride], p[0], p[1], p[2], margin_m));
  }
}

void ReachabilityLookup::lookupPoseBatch(const double* X_BasePanel_rowmajor, std::size_t count,
                                         double margin_m,
                                         const LookupBatchOutput& out) const noexcept {
  const double tolerance = kNormalHorizontalTolerance;
  for (std::size_t q = 0; q < count; ++q) {
    const double* X = X_BasePanel_rowmajor + 16 * q;
    bool finite = true;
    for (int e = 0; e < 16; ++e) {
      finite = finite && std::isfinite(X[e]);
    }
    const bool affine = finite && std::fabs(X[12]) <= tolerance && std::fabs(X[13]) <= tolerance &&
                        std::fabs(X[14]) <= tolerance && std::fabs(X[15] - 1.0) <= tolerance;
    double yaw_rad = 0.0;
    // Row-major: column 2 (the normal) is X[2], X[6], X[10]; the translation X[3], X[7], X[11].
    if (!affine || !horizontalNormalYaw(X[2], X[6], X[10], &yaw_rad)) {
      writeResult(out, q, invalidResult());
      continue;
    }
    writeResult(out, q, lookupImpl(yaw_rad, X[3], X[7], X[11], margin_m));
  }
}

void ReachabilityLookup::snapBatch(const double* wall_yaw_rad, std::size_t count,
                                   std::int32_t* sample_index, double* sample_yaw_rad,
                                   double* redirection_rad) const noexcept {
  for (std::size_t q = 0; q < count; ++q) {
    const SnapResult r = snap(wall_yaw_rad[q]);
    if (sample_index != nullptr) sample_index[q] = r.sample_index;
    if (sample_yaw_rad != nullptr) sample_yaw_rad[q] = r.sample_yaw_rad;
    if (redirection_rad != nullptr) redirection_rad[q] = r.redirection_rad;
  }
}

}  // namespace hwall::map
