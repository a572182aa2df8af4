// The tracker's clustering stage (clusterPoints, stages.hpp): single-linkage Euclidean
// clusters by union-find over a grid of tolerance-sized cells.
#include <algorithm>
#include <array>
#include <limits>
#include <numeric>

#include "hwall/tracking/stages.hpp"

namespace hwall::tracking {

namespace {

struct UnionFind {
  std::vector<int> parent;
  void reset(std::size_t n) {
    parent.resize(n);
    std::iota(parent.begin(), parent.end(), 0);
  }
  int find(int i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      int& p = parent[static_cast<std::size_t>(i)];
      p = parent[static_cast<std::size_t>(p)];  // path halving
      i = p;
    }
    return i;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// The 13 neighbour offsets after (0, 0, 0) in lexicographic order: each unordered pair of
// neighbouring cells is visited once.
std::array<Eigen::Vector3i, 13> forwardOffsets() {
  std::array<Eigen::Vector3i, 13> out;
  std::size_t k = 0;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz)
        if (dx > 0 || (dx == 0 && (dy > 0 || (dy == 0 && dz > 0)))) out[k++] = Eigen::Vector3i(dx, dy, dz);
  return out;
}

}  // namespace

std::vector<ClusterInfo> clusterPoints(const Cloud& cloud, double tolerance_m, int min_points) {
  std::vector<ClusterInfo> out;
  const std::size_t n = cloud.points.size();
  if (n == 0) return out;
  const float inverse_cell = static_cast<float>(1.0 / tolerance_m);
  const float tol2 = static_cast<float>(tolerance_m * tolerance_m);
  auto at = [&](int i) { return cloud.points[static_cast<std::size_t>(i)].getVector3fMap(); };

  // The points of each cell, contiguous (counting sort by cell number).
  detail::GridIndex grid;
  grid.clear(n / 4 + 16);
  std::vector<int> cell_of(n);
  for (std::size_t i = 0; i < n; ++i) cell_of[i] = grid.insert(detail::cellKey(at(static_cast<int>(i)), inverse_cell));
  const std::size_t cells = grid.size();
  std::vector<int> start(cells + 1, 0);
  for (int c : cell_of) ++start[static_cast<std::size_t>(c) + 1];
  for (std::size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
  std::vector<int> member(n), fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) member[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] = static_cast<int>(i);

  UnionFind uf;
  uf.reset(n);
  auto linkAll = [&](int a0, int a1, int b0, int b1, bool same) {
    for (int a = a0; a < a1; ++a) {
      const int i = member[static_cast<std::size_t>(a)];
      const Eigen::Vector3f p = at(i);
      for (int b = same ? a + 1 : b0; b < b1; ++b) {
        const int j = member[static_cast<std::size_t>(b)];
        if ((at(j) - p).squaredNorm() <= tol2 && uf.find(i) != uf.find(j)) uf.unite(i, j);
      }
    }
  };
  // Within each cell; a cell whose points all joined is `whole` (it stays so).
  std::vector<char> whole(cells, 0);
  for (std::size_t c = 0; c < cells; ++c) {
    linkAll(start[c], start[c + 1], start[c], start[c + 1], true);
    const int root = uf.find(member[static_cast<std::size_t>(start[c])]);
    bool all = true;
    for (int a = start[c] + 1; a < start[c + 1] && all; ++a) all = uf.find(member[static_cast<std::size_t>(a)]) == root;
    whole[c] = all ? 1 : 0;
  }
  // Across neighbouring cells. Two whole cells: joined already, or one close pair joins them.
  static const std::array<Eigen::Vector3i, 13> offsets = forwardOffsets();
  for (std::size_t c = 0; c < cells; ++c) {
    const Eigen::Vector3i ijk = detail::unpackCell(grid.key(static_cast<int>(c)));
    for (const Eigen::Vector3i& o : offsets) {
      const int d = grid.find(detail::packCell(ijk.x() + o.x(), ijk.y() + o.y(), ijk.z() + o.z()));
      if (d < 0) continue;
      const std::size_t du = static_cast<std::size_t>(d);
      if (whole[c] && whole[du]) {
        const int ri = member[static_cast<std::size_t>(start[c])], rj = member[static_cast<std::size_t>(start[du])];
        if (uf.find(ri) == uf.find(rj)) continue;
        bool joined = false;
        for (int a = start[c]; a < start[c + 1] && !joined; ++a) {
          const Eigen::Vector3f p = at(member[static_cast<std::size_t>(a)]);
          for (int b = start[du]; b < start[du + 1]; ++b) {
            if ((at(member[static_cast<std::size_t>(b)]) - p).squaredNorm() <= tol2) {
              joined = true;
              break;
            }
          }
        }
        if (joined) uf.unite(ri, rj);
      } else {
        linkAll(start[c], start[c + 1], start[du], start[du + 1], false);
      }
    }
  }

  // The components, the small ones dropped.
  std::vector<int> label(n, -1);
  std::vector<int> sizes;
  std::vector<int> root_label(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = static_cast<std::size_t>(uf.find(static_cast<int>(i)));
    if (root_label[r] < 0) {
      root_label[r] = static_cast<int>(sizes.size());
      sizes.push_back(0);
    }
    label[i] = root_label[r];
    ++sizes[static_cast<std::size_t>(label[i])];
  }
  std::vector<int> kept(sizes.size(), -1);
  for (std::size_t l = 0; l < sizes.size(); ++l) {
    if (sizes[l] < std::max(1, min_points)) continue;
    kept[l] = static_cast<int>(out.size());
    out.emplace_back();
    out.back().indices.reserve(static_cast<std::size_t>(sizes[l]));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const int k = kept[static_cast<std::size_t>(label[i])];
    if (k >= 0) out[static_cast<std::size_t>(k)].indices.push_back(static_cast<int>(i));
  }
  for (ClusterInfo& info : out) {
    info.min_m = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    info.max_m = -info.min_m;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i : info.indices) {
      const Eigen::Vector3f p = at(i);
      sum += p.cast<double>();
      info.min_m = info.min_m.cwiseMin(p);
      info.max_m = info.max_m.cwiseMax(p);
    }
    info.centroid = (sum / static_cast<double>(info.indices.size())).cast<float>();
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const ClusterInfo& a, const ClusterInfo& b) { return a.indices.size() > b.indices.size(); });
  return out;
}

}  // namespace hwall::tracking
