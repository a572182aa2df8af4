// The tracker's voxel stage: VoxelAccumulator, downsampleVoxels, and cropFloorVoxels (crop,
// floor and voxels in one pass over the organised cloud). stages.hpp says what each does.
#include <cmath>
#include <cstring>

#include "hwall/tracking/stages.hpp"

namespace hwall::tracking {

void VoxelAccumulator::reset(double voxel_m) {
  grid_.clear(std::max<std::size_t>(4096, sums_.size()));
  sums_.clear();
  inverse_voxel_ = static_cast<float>(1.0 / voxel_m);
  last_key_ = detail::GridIndex::kEmpty;
  last_ = -1;
  points_ = 0;
}

void VoxelAccumulator::centroids(Cloud& out) const {
  out.points.resize(sums_.size());
  for (std::size_t v = 0; v < sums_.size(); ++v) {
    const Eigen::Vector4f& s = sums_[v];
    out.points[v].getVector3fMap() = s.head<3>() / s.w();
  }
  out.width = static_cast<std::uint32_t>(sums_.size());
  out.height = 1;
  out.is_dense = true;
}

void downsampleVoxels(const Cloud& in, double voxel_m, Cloud& out) {
  VoxelAccumulator voxels;
  voxels.reset(voxel_m);
  for (const pcl::PointXYZ& p : in.points) voxels.add(p.getVector3fMap());
  voxels.centroids(out);
}

std::size_t cropFloorVoxels(const CloudView& cloud, const Eigen::Isometry3d& X_BaseCamera, const UserVolume& volume,
                            const std::optional<FloorPlane>& floor, double floor_distance_m, double voxel_m,
                            VoxelAccumulator& voxels, std::size_t* in_volume) {
  voxels.reset(voxel_m);
  std::size_t cropped = 0;
  const Eigen::Matrix3f R = X_BaseCamera.linear().cast<float>();
  const Eigen::Vector3f t = X_BaseCamera.translation().cast<float>();
  // No floor: a plane below everything (n . p - d >= limit always holds in the volume).
  const Eigen::Vector3f n = floor ? floor->n : Eigen::Vector3f::UnitZ();
  const float limit = floor ? floor->d + static_cast<float>(floor_distance_m) : -std::numeric_limits<float>::infinity();
  const std::size_t count = static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height);
  const unsigned char* data = cloud.data;
  for (std::size_t i = 0; i < count; ++i, data += cloud.point_step_bytes) {
    float xyz[3];
    std::memcpy(xyz, data, sizeof xyz);
    if (!std::isfinite(xyz[2]) || !std::isfinite(xyz[0]) || !std::isfinite(xyz[1])) continue;
    const Eigen::Vector3f p = R * Eigen::Map<const Eigen::Vector3f>(xyz) + t;
    if (!volume.contains(p)) continue;
    ++cropped;
    if (n.dot(p) < limit) continue;
    voxels.add(p);
  }
  if (in_volume) *in_volume = cropped;
  return voxels.points();
}

}  // namespace hwall::tracking
