// A sparse 3-D grid for the tracker's voxel stages (crop-and-voxelise, clustering): integer cell
// coordinates (floor(p / cell), the same partition as PCL's VoxelGrid) packed into one 64-bit
// key, and an open-addressing hash from key to a dense cell number 0, 1, 2, ... in the order
// the cells were first met. Cleared per frame without freeing (the table is reused).
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <vector>

namespace hwall::tracking::detail {

// 21 bits per axis, offset so that negative coordinates pack: +-1 048 576 cells (12 km at
// 12 mm), far beyond any crop volume.
constexpr std::int64_t kCellOffset = 1 << 20;

inline std::uint64_t packCell(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return (static_cast<std::uint64_t>(ix + kCellOffset) << 42) | (static_cast<std::uint64_t>(iy + kCellOffset) << 21) |
         static_cast<std::uint64_t>(iz + kCellOffset);
}
inline Eigen::Vector3i unpackCell(std::uint64_t key) {
  const std::uint64_t mask = (1u << 21) - 1;
  return Eigen::Vector3i(static_cast<int>(static_cast<std::int64_t>((key >> 42) & mask) - kCellOffset),
                         static_cast<int>(static_cast<std::int64_t>((key >> 21) & mask) - kCellOffset),
                         static_cast<int>(static_cast<std::int64_t>(key & mask) - kCellOffset));
}
inline std::uint64_t cellKey(const Eigen::Vector3f& p, float inverse_cell) {
  return packCell(static_cast<std::int64_t>(std::floor(p.x() * inverse_cell)),
                  static_cast<std::int64_t>(std::floor(p.y() * inverse_cell)),
                  static_cast<std::int64_t>(std::floor(p.z() * inverse_cell)));
}

class GridIndex {
 public:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  // Forgets every cell; keeps room for about `expected_cells` without growing.
  void clear(std::size_t expected_cells = 4096) {
    std::size_t size = 1024;
    while (size < 2 * expected_cells) size *= 2;
    if (keys_.size() != size) {
      resize(size);
    } else {
      std::fill(keys_.begin(), keys_.end(), kEmpty);
    }
    count_ = 0;
    cells_.clear();
  }
  std::size_t size() const { return count_; }
  // The cell number of `key`, inserting it (as the next number) if new.
  int insert(std::uint64_t key) {
    if (2 * (count_ + 1) > keys_.size()) grow();
    std::size_t slot = hash(key);
    while (true) {
      if (keys_[slot] == key) return values_[slot];
      if (keys_[slot] == kEmpty) {
        keys_[slot] = key;
        values_[slot] = static_cast<int>(count_);
        cells_.push_back(key);
        return static_cast<int>(count_++);
      }
      slot = (slot + 1) & (keys_.size() - 1);
    }
  }
  // The cell number of `key`, or -1.
  int find(std::uint64_t key) const {
    if (keys_.empty()) return -1;
    std::size_t slot = hash(key);
    while (true) {
      if (keys_[slot] == key) return values_[slot];
      if (keys_[slot] == kEmpty) return -1;
      slot = (slot + 1) & (keys_.size() - 1);
    }
  }
  // The key of cell number c.
  std::uint64_t key(int c) const { return cells_[static_cast<std::size_t>(c)]; }

 private:
  // Fibonacci hashing: the top bits of key * 2^64 / phi.
  std::size_t hash(std::uint64_t key) const { return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  void resize(std::size_t size) {
    keys_.assign(size, kEmpty);
    values_.assign(size, -1);
    shift_ = 64;
    for (std::size_t s = size; s > 1; s /= 2) --shift_;
  }
  void grow() {
    const std::vector<std::uint64_t>& old = cells_;
    resize(std::max<std::size_t>(1024, 2 * keys_.size()));
    for (std::size_t c = 0; c < old.size(); ++c) {
      std::size_t slot = hash(old[c]);
      while (keys_[slot] != kEmpty) slot = (slot + 1) & (keys_.size() - 1);
      keys_[slot] = old[c];
      values_[slot] = static_cast<int>(c);
    }
  }

  std::vector<std::uint64_t> keys_;
  std::vector<int> values_;
  std::vector<std::uint64_t> cells_;  // key of each cell number
  std::size_t count_ = 0;
  int shift_ = 64;
};

}  // namespace hwall::tracking::detail
