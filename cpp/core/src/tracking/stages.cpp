#include "hwall/tracking/stages.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>

namespace hwall::tracking {

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3f point(const Cloud& cloud, int i) { return cloud.points[static_cast<std::size_t>(i)].getVector3fMap(); }

void compact(Cloud& cloud, std::size_t n) {
  cloud.points.resize(n);
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.height = 1;
  cloud.is_dense = true;
}

std::string fmt(const char* format, double a = 0, double b = 0, double c = 0, double d = 0) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer, format, a, b, c, d);
  return buffer;
}

// The k-th largest of values (k from 1), or the smallest if there are fewer.
float kthLargest(std::vector<float> values, std::size_t k) {
  if (values.empty()) return 0.0f;
  k = std::min(k, values.size());
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k - 1), values.end(), std::greater<float>());
  return values[k - 1];
}

struct Pca {
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // smallest eigenvector
  Eigen::Vector3f mid_axis = Eigen::Vector3f::UnitY(), major_axis = Eigen::Vector3f::UnitX();
  float flatness = 1.0f;                             // lambda_min / lambda_mid
};
Pca pca(const Cloud& cloud, const std::vector<int>& indices) {
  Pca out;
  if (indices.empty()) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : indices) mean += point(cloud, i).cast<double>();
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d d = point(cloud, i).cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  out.mean = mean.cast<float>();
  out.normal = eig.eigenvectors().col(0).cast<float>();
  out.mid_axis = eig.eigenvectors().col(1).cast<float>();
  out.major_axis = eig.eigenvectors().col(2).cast<float>();
  out.flatness = eig.eigenvalues()(1) > 0 ? static_cast<float>(eig.eigenvalues()(0) / eig.eigenvalues()(1)) : 1.0f;
  return out;
}

}  // namespace

const char* toString(TrackResult r) {
  switch (r) {
    case TrackResult::kTracked: return "tracked";
    case TrackResult::kEmptyCloud: return "empty_cloud";
    case TrackResult::kAllInvalid: return "all_invalid";
    case TrackResult::kUnorganised: return "unorganised";
    case TrackResult::kWrongSize: return "wrong_size";
    case TrackResult::kWrongFrame: return "wrong_frame";
    case TrackResult::kStaleJoints: return "stale_joints";
    case TrackResult::kBadInput: return "bad_input";
    case TrackResult::kNoUser: return "no_user";
    case TrackResult::kTwoPeople: return "two_people";
    case TrackResult::kHandHidden: return "hand_hidden";
    case TrackResult::kOutlier: return "outlier";
  }
  return "?";
}

Eigen::Vector3f CloudView::at(std::size_t i) const {
  Eigen::Vector3f p;
  std::memcpy(p.data(), data + i * point_step_bytes, 3 * sizeof(float));
  return p;
}

TrackResult checkCloud(const CloudView& cloud, const TrackerParams& params, std::string& diagnostic,
                       std::size_t* num_valid) {
  if (num_valid) *num_valid = 0;
  const std::size_t n = static_cast<std::size_t>(std::max(cloud.width, 0)) * static_cast<std::size_t>(std::max(cloud.height, 0));
  if (!cloud.data || n == 0 || cloud.size_bytes == 0) {
    diagnostic = "empty cloud (" + std::to_string(cloud.width) + " x " + std::to_string(cloud.height) +
                 ", " + std::to_string(cloud.size_bytes) + " bytes): is the camera driver publishing?";
    return TrackResult::kEmptyCloud;
  }
  if (cloud.frame_id != params.camera_frame) {
    diagnostic = "cloud in frame '" + cloud.frame_id + "', expected '" + params.camera_frame +
                 "' (the depth camera's optical frame; set camera_frame if the driver names it otherwise)";
    return TrackResult::kWrongFrame;
  }
  if (cloud.height <= 1 || cloud.width <= 1) {
    diagnostic = "unorganised cloud (" + std::to_string(cloud.width) + " x " + std::to_string(cloud.height) +
                 "): the tracker needs the camera's organised image (the driver's depth/points, not a filtered cloud)";
    return TrackResult::kUnorganised;
  }
  if (cloud.width != params.expected_width || cloud.height != params.expected_height) {
    diagnostic = "cloud is " + std::to_string(cloud.width) + " x " + std::to_string(cloud.height) + ", expected " +
                 std::to_string(params.expected_width) + " x " + std::to_string(params.expected_height) +
                 " (set the camera's resolution, or expected_width/expected_height)";
    return TrackResult::kWrongSize;
  }
  if (cloud.point_step_bytes < 12 || cloud.size_bytes < (n - 1) * cloud.point_step_bytes + 12) {
    diagnostic = "cloud buffer of " + std::to_string(cloud.size_bytes) + " bytes is short for " + std::to_string(n) +
                 " points of " + std::to_string(cloud.point_step_bytes) + " bytes (x, y, z float32 at its start)";
    return TrackResult::kWrongSize;
  }
  if (!std::isfinite(cloud.stamp_s)) {
    diagnostic = "cloud stamp is not finite";
    return TrackResult::kBadInput;
  }
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    float z;
    std::memcpy(&z, cloud.data + i * cloud.point_step_bytes + 8, sizeof z);
    valid += std::isfinite(z) ? 1 : 0;
  }
  if (num_valid) *num_valid = valid;
  if (valid == 0) {
    diagnostic = "every point of the cloud is NaN (the camera sees nothing in range: covered, or too close)";
    return TrackResult::kAllInvalid;
  }
  return TrackResult::kTracked;
}

UserVolume UserVolume::fromParams(const TrackerParams& p) {
  UserVolume v;
  v.min_m = Eigen::Vector3d(p.volume_min_x_m, p.volume_min_y_m, p.volume_min_z_m).cast<float>();
  v.max_m = Eigen::Vector3d(p.volume_max_x_m, p.volume_max_y_m, p.volume_max_z_m).cast<float>();
  return v;
}

void cropToUserVolume(const CloudView& cloud, const Eigen::Isometry3d& X_BaseCamera, const UserVolume& volume,
                      Cloud& out, std::vector<int>* pixel_indices) {
  out.points.clear();
  if (pixel_indices) pixel_indices->clear();
  const Eigen::Matrix3f R = X_BaseCamera.linear().cast<float>();
  const Eigen::Vector3f t = X_BaseCamera.translation().cast<float>();
  const std::size_t n = static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p_Camera = cloud.at(i);
    if (!std::isfinite(p_Camera.z()) || !std::isfinite(p_Camera.x()) || !std::isfinite(p_Camera.y())) continue;
    const Eigen::Vector3f p = R * p_Camera + t;
    if (!volume.contains(p)) continue;
    out.points.emplace_back(p.x(), p.y(), p.z());
    if (pixel_indices) pixel_indices->push_back(static_cast<int>(i));
  }
  compact(out, out.points.size());
}

std::optional<FloorPlane> fitFloor(const Cloud& cloud, const TrackerParams& params) {
  Cloud::Ptr candidates(new Cloud);
  for (const pcl::PointXYZ& p : cloud.points)
    if (p.z < params.floor_search_max_z_m) candidates->points.push_back(p);
  // At most 20000 candidates (a strided subset): RANSAC needs no more.
  if (candidates->points.size() > 20000) {
    const std::size_t stride = candidates->points.size() / 20000 + 1;
    std::size_t k = 0;
    for (std::size_t i = 0; i < candidates->points.size(); i += stride) candidates->points[k++] = candidates->points[i];
    candidates->points.resize(k);
  }
  compact(*candidates, candidates->points.size());
  if (static_cast<int>(candidates->points.size()) < params.floor_min_points) return std::nullopt;
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(Eigen::Vector3f::UnitZ());
  seg.setEpsAngle(params.floor_max_tilt_deg * kPi / 180.0);
  seg.setDistanceThreshold(params.floor_ransac_threshold_m);
  seg.setMaxIterations(200);
  seg.setInputCloud(candidates);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  seg.segment(inliers, coefficients);
  if (static_cast<int>(inliers.indices.size()) < params.floor_min_points || coefficients.values.size() != 4)
    return std::nullopt;
  FloorPlane f;
  Eigen::Vector3f n(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  float d = -coefficients.values[3];
  const float norm = n.norm();
  if (!(norm > 0.0f)) return std::nullopt;
  n /= norm;
  d /= norm;
  if (n.z() < 0.0f) {
    n = -n;
    d = -d;
  }
  f.n = n;
  f.d = d;
  f.inliers = static_cast<int>(inliers.indices.size());
  return f;
}

void removeFloor(const FloorPlane& floor, double floor_distance_m, Cloud& cloud) {
  std::size_t k = 0;
  const float limit = static_cast<float>(floor_distance_m);
  for (const pcl::PointXYZ& p : cloud.points)
    if (floor.distance(p.getVector3fMap()) >= limit) cloud.points[k++] = p;
  compact(cloud, k);
}

std::size_t removeRobotPoints(const std::vector<PosedShape>& shapes, const std::optional<FrontOfBoard>& keep,
                              Cloud& cloud) {
  // The box around every shape's bounding sphere: most of the user's points are outside it.
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  for (const PosedShape& s : shapes) {
    lo = lo.cwiseMin(s.p_BaseCentre_m - Eigen::Vector3f::Constant(s.bound_radius_m));
    hi = hi.cwiseMax(s.p_BaseCentre_m + Eigen::Vector3f::Constant(s.bound_radius_m));
  }
  std::size_t k = 0;
  const std::size_t n = cloud.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = cloud.points[i].getVector3fMap();
    bool robot = false;
    const bool near = (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
    if (near && !(keep && keep->contains(p))) {
      for (const PosedShape& s : shapes) {
        if (s.contains(p)) {
          robot = true;
          break;
        }
      }
    }
    if (!robot) cloud.points[k++] = cloud.points[i];
  }
  compact(cloud, k);
  return n - k;
}

Eigen::Vector3f topPoint(const Cloud& cloud, const std::vector<int>& indices) {
  if (indices.empty()) return Eigen::Vector3f::Zero();
  // The third highest point (a stray noisy point above the head does not set the top).
  std::vector<std::pair<float, int>> top;
  for (int i : indices) {
    top.emplace_back(cloud.points[static_cast<std::size_t>(i)].z, i);
    std::push_heap(top.begin(), top.end(), std::greater<>());
    if (top.size() > 3) {
      std::pop_heap(top.begin(), top.end(), std::greater<>());
      top.pop_back();
    }
  }
  std::sort_heap(top.begin(), top.end(), std::greater<>());
  return point(cloud, top.back().second);
}

TrackResult chooseUser(const Cloud& cloud, const std::vector<ClusterInfo>& clusters, const TrackerParams& params,
                       const std::optional<Eigen::Vector3f>& p_BaseHeadTrack, std::vector<int>& user_indices,
                       std::string& diagnostic) {
  user_indices.clear();
  std::vector<std::size_t> persons;
  std::vector<Eigen::Vector3f> tops;
  std::string far;
  auto height = [](const ClusterInfo& info) { return info.height_m(); };
  auto personLike = [&](const ClusterInfo& info) {
    return static_cast<int>(info.indices.size()) >= params.person_min_points && height(info) >= params.person_min_height_m;
  };
  // The person-like clusters, highest top first; one whose footprint (its occupied cells of
  // person_separation_m on the floor plane) touches a higher one's (8-neighbourhood) is a part
  // of that person: the robot's arm in front of the user cuts the user's cluster in two.
  std::vector<std::size_t> candidates;
  std::vector<Eigen::Vector3f> candidate_tops;
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (!personLike(clusters[c])) continue;
    candidates.push_back(c);
    candidate_tops.push_back(topPoint(cloud, clusters[c].indices));
  }
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return candidate_tops[a].z() > candidate_tops[b].z(); });
  const float inverse_cell = static_cast<float>(1.0 / std::max(1e-3, params.person_separation_m));
  auto footprintKey = [&](const Eigen::Vector3f& p, int dx, int dy) {
    return detail::packCell(static_cast<std::int64_t>(std::floor(p.x() * inverse_cell)) + dx,
                            static_cast<std::int64_t>(std::floor(p.y() * inverse_cell)) + dy, 0);
  };
  std::vector<detail::GridIndex> footprints;  // per person, the cells of its parts
  std::vector<std::vector<std::size_t>> parts;  // per person, its clusters
  for (std::size_t k : order) {
    const ClusterInfo& info = clusters[candidates[k]];
    std::size_t g = 0;
    for (; g < persons.size(); ++g) {
      bool touches = false;
      for (int i : info.indices) {
        const Eigen::Vector3f p = point(cloud, i);
        for (int dx = -1; dx <= 1 && !touches; ++dx)
          for (int dy = -1; dy <= 1 && !touches; ++dy) touches = footprints[g].find(footprintKey(p, dx, dy)) >= 0;
        if (touches) break;
      }
      if (touches && params.person_separation_m > 0.0) break;
    }
    if (g == persons.size()) {
      persons.push_back(candidates[k]);
      tops.push_back(candidate_tops[k]);
      parts.emplace_back();
      footprints.emplace_back();
      footprints.back().clear(256);
    }
    parts[g].push_back(candidates[k]);
    for (int i : info.indices) footprints[g].insert(footprintKey(point(cloud, i), 0, 0));
  }
  // Continuity: with a live track, the one person must be where the track is (a stranger who
  // walked in as the user left is not the user). Two people are refused whatever the track.
  if (persons.size() == 1 && p_BaseHeadTrack &&
      (tops.front() - *p_BaseHeadTrack).head<2>().norm() > params.user_merge_radius_m) {
    far = fmt(" (a person at (%.2f, %.2f) m is %.2f m from the tracked head: not the user)", tops.front().x(),
              tops.front().y(), (tops.front() - *p_BaseHeadTrack).head<2>().norm());
    persons.clear();
  }
  if (persons.empty()) {
    const ClusterInfo* biggest = clusters.empty() ? nullptr : &clusters.front();
    diagnostic = "no person in the user volume: " + std::to_string(clusters.size()) + " clusters" +
                 (biggest ? fmt(", the biggest %.0f points and %.2f m tall", static_cast<double>(biggest->indices.size()),
                                height(*biggest))
                          : std::string()) +
                 fmt(" (a person: >= %.0f points, >= %.2f m tall)", params.person_min_points, params.person_min_height_m) + far;
    return TrackResult::kNoUser;
  }
  if (persons.size() > 1) {
    diagnostic = std::to_string(persons.size()) + " people in the user volume, tops at";
    for (const Eigen::Vector3f& t : tops) diagnostic += fmt(" (%.2f, %.2f, %.2f)", t.x(), t.y(), t.z());
    diagnostic += " m: the tracker cannot tell whose hand to follow (one person in the volume)";
    return TrackResult::kTwoPeople;
  }
  for (std::size_t c : parts.front()) user_indices.insert(user_indices.end(), clusters[c].indices.begin(), clusters[c].indices.end());
  const Eigen::Vector2f top_xy = tops.front().head<2>();
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    const ClusterInfo& info = clusters[c];
    if (!personLike(info) && (info.centroid.head<2>() - top_xy).norm() <= params.user_merge_radius_m)
      user_indices.insert(user_indices.end(), info.indices.begin(), info.indices.end());
  }
  return TrackResult::kTracked;
}

bool hiddenFromCamera(const std::vector<PosedShape>& occluders, const Eigen::Vector3f& p_Base_m,
                      const Eigen::Vector3f& p_BaseCamera_m, float skip_m) {
  const Eigen::Vector3f to_camera = p_BaseCamera_m - p_Base_m;
  const float length = to_camera.norm();
  if (!(length > skip_m)) return false;
  const Eigen::Vector3f u = to_camera / length;
  constexpr float kStep_m = 0.005f;
  for (const PosedShape& s : occluders) {
    // The segment's part inside the shape's bounding sphere.
    const Eigen::Vector3f w = s.p_BaseCentre_m - p_Base_m;
    const float along = w.dot(u);
    const float miss2 = w.squaredNorm() - along * along;
    const float r2 = s.bound_radius_m * s.bound_radius_m;
    if (miss2 > r2) continue;
    const float half = std::sqrt(r2 - miss2);
    const float t0 = std::max(skip_m, along - half), t1 = std::min(length, along + half);
    for (float t = t0; t <= t1; t += kStep_m)
      if (s.contains(p_Base_m + t * u)) return true;
  }
  return false;
}

double palmHiddenFraction(const std::vector<PosedShape>& occluders, const Eigen::Vector3f& p_BasePalm_m,
                          const Eigen::Vector3f& p_BaseCamera_m, double radius_m, const UserVolume& volume) {
  const Eigen::Vector3f view = p_BaseCamera_m - p_BasePalm_m;
  if (!(view.norm() > 1e-6f)) return 1.0;
  const Eigen::Vector3f a = view.unitOrthogonal(), b = view.normalized().cross(a);
  int hidden = 0, n = 0;
  const float r = static_cast<float>(radius_m);
  for (int k = -1; k < 8; ++k) {
    const float angle = static_cast<float>(k * kPi / 4.0);
    const Eigen::Vector3f q = k < 0 ? p_BasePalm_m : Eigen::Vector3f(p_BasePalm_m + r * (std::cos(angle) * a + std::sin(angle) * b));
    ++n;
    hidden += !volume.contains(q) || hiddenFromCamera(occluders, q, p_BaseCamera_m) ? 1 : 0;
  }
  return static_cast<double>(hidden) / n;
}

TrackResult findHand(const Cloud& cloud, const std::vector<int>& user_indices, const Eigen::Vector3f& p_BaseHeadTop_m,
                     const Eigen::Vector3f& p_BaseCamera_m, const TrackerParams& params, HandMeasurement& hand,
                     std::string& diagnostic, const std::optional<FrontOfBoard>& board) {
  hand = HandMeasurement{};
  Eigen::Vector2f d = -p_BaseHeadTop_m.head<2>();  // toward the robot (the base's z axis)
  if (!(d.norm() > 1e-3f)) {
    diagnostic = "the user stands on the robot's axis: no direction toward it";
    return TrackResult::kHandHidden;
  }
  d.normalize();
  // At the board (enough of the user within hand_depth_m in front of its face, over its
  // rectangle widened by hand_radius_m): the hand is the user's extremity toward the board's
  // face, along its normal (3-D), not horizontally toward the robot's axis (a board held off to the side, a
  // wrist nearer the axis than the palm).
  Eigen::Vector3f toward_board = Eigen::Vector3f::Zero();
  if (board) {
    const Eigen::Vector3f n_Base = board->X_BoardBase.linear().row(2).transpose();  // the face's normal (user side)
    const float r = static_cast<float>(params.hand_radius_m);
    int near_face = 0;
    for (int i : user_indices) {
      const Eigen::Vector3f q = board->X_BoardBase * point(cloud, i);
      near_face += q.z() >= board->front_m && q.z() <= board->face_m + params.hand_depth_m &&
                           std::abs(q.x()) <= board->half_m.x() + r &&
                           std::abs(q.y()) <= board->half_m.y() + r
                       ? 1
                       : 0;
    }
    if (near_face >= params.hand_min_points) {
      toward_board = -n_Base;
      hand.at_board = true;
    }
  }
  // The direction the hand is sought along: horizontal toward the axis, or into the board's face.
  const Eigen::Vector3f d3 = hand.at_board ? toward_board : Eigen::Vector3f(d.x(), d.y(), 0.0f);
  auto ahead = [&](const Eigen::Vector3f& p) { return (p - p_BaseHeadTop_m).dot(d3); };
  std::vector<float> s;
  s.reserve(user_indices.size());
  for (int i : user_indices) s.push_back(ahead(point(cloud, i)));
  const float reach = kthLargest(s, 3);
  hand.reach_m = reach;
  if (reach < params.reach_min_m && !hand.at_board) {
    diagnostic = fmt("no reaching hand: the user's extremity toward the robot is %.2f m ahead of the head (< reach_min_m "
                     "%.2f m)",
                     reach, params.reach_min_m);
    return TrackResult::kHandHidden;
  }
  // The extremity: the point of that reach nearest the user's extremity direction.
  Eigen::Vector3f e = Eigen::Vector3f::Zero();
  float best = std::numeric_limits<float>::infinity();
  for (std::size_t k = 0; k < user_indices.size(); ++k) {
    const float gap = std::abs(s[k] - reach);
    if (gap < best) {
      best = gap;
      e = point(cloud, user_indices[k]);
    }
  }
  const float r2 = static_cast<float>(params.hand_radius_m * params.hand_radius_m);
  auto gather = [&](const Eigen::Vector3f& centre) {
    hand.indices.clear();
    for (std::size_t k = 0; k < user_indices.size(); ++k) {
      if (s[k] < reach - params.hand_depth_m) continue;
      if ((point(cloud, user_indices[k]) - centre).squaredNorm() > r2) continue;
      hand.indices.push_back(user_indices[k]);
    }
  };
  gather(e);
  if (static_cast<int>(hand.indices.size()) < params.hand_min_points) {
    diagnostic = fmt("the hand is hidden: %.0f points at the user's extremity (< hand_min_points %.0f)",
                     static_cast<double>(hand.indices.size()), params.hand_min_points);
    return TrackResult::kHandHidden;
  }
  // The hand's outer face along its normal (toward the robot): the hand's points give a first
  // normal, the face's points the final one; the extremity is a corner of the hand, so the
  // hand's points are gathered again about the face's centre (the whole face, not the part
  // near the corner).
  Pca fit = pca(cloud, hand.indices);
  // At the board the palm lies on its face: the face's normal is the first guess (the hand's
  // points with the forearm in them would tilt a PCA normal).
  Eigen::Vector3f n = hand.at_board ? d3 : (fit.normal.dot(d3) < 0.0f ? -fit.normal : fit.normal);
  std::vector<int> face;
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<float> t;
    t.reserve(hand.indices.size());
    for (int i : hand.indices) t.push_back(point(cloud, i).dot(n));
    // The face's level: the median of the outer layer (its top is a noisy extreme, so a band
    // below the top would keep the face's forward noise and cut its backward noise).
    const float top = kthLargest(t, 3);
    std::vector<float> layer;
    for (float v : t)
      if (v >= top - params.palm_face_band_m) layer.push_back(v);
    const float level = kthLargest(layer, layer.size() / 2 + 1);
    const float half_band = 0.5f * static_cast<float>(params.palm_face_band_m);
    face.clear();
    for (std::size_t k = 0; k < hand.indices.size(); ++k)
      if (std::abs(t[k] - level) <= half_band) face.push_back(hand.indices[k]);
    fit = pca(cloud, face);
    if (face.size() >= 6) n = fit.normal.dot(d3) < 0.0f ? -fit.normal : fit.normal;
    if (pass == 0) gather(fit.mean);
  }
  hand.face_points = static_cast<int>(face.size());
  // A palm facing away from the robot by more than 60 deg is not a reach for the wall: the
  // face seen is a side of the hand (a grazing view).
  hand.normal_valid = face.size() >= 6 && fit.flatness < params.normal_max_flatness && n.dot(d3) >= 0.5f;
  const Eigen::Vector3f n_used = hand.normal_valid ? n : d3;
  // The face's centre: along the normal its median level, in its plane the middle of its
  // extent (robust: the third point from each end). Not the centroid: the side of the hand
  // that faces the camera adds points at one edge and would pull it there.
  Eigen::Vector3f c = fit.mean;
  if (face.size() >= 6) {
    std::vector<float> level_values;
    for (int i : face) level_values.push_back(point(cloud, i).dot(n));
    const float level = kthLargest(level_values, level_values.size() / 2 + 1);
    c += (level - c.dot(n)) * n;
    for (const Eigen::Vector3f& axis : {fit.mid_axis, fit.major_axis}) {
      const Eigen::Vector3f a = (axis - axis.dot(n) * n).normalized();
      std::vector<float> along, against;
      for (int i : face) {
        along.push_back((point(cloud, i) - c).dot(a));
        against.push_back(-along.back());
      }
      const float hi = kthLargest(along, 3), lo = -kthLargest(against, 3);
      c += 0.5f * (hi + lo) * a;
    }
  }
  // The camera on the normal's side sees the palm; on the other side, the back of the hand.
  hand.back_seen = (p_BaseCamera_m - c).dot(n_used) < 0.0f;
  hand.p_BasePalm_m = hand.back_seen ? Eigen::Vector3f(c + static_cast<float>(params.hand_thickness_m) * n_used) : c;
  hand.n_BasePalm = hand.normal_valid ? n : Eigen::Vector3f::Zero();
  return TrackResult::kTracked;
}

bool findHead(const Cloud& cloud, const std::vector<int>& user_indices, const std::vector<int>& hand_indices,
              const std::optional<Eigen::Vector3f>& near, const Eigen::Vector3f& p_BaseCamera_m,
              const TrackerParams& params, Eigen::Vector3f& p_BaseHead_m) {
  // Candidates: the user's points away from the hand, near `near` (horizontally).
  std::vector<char> is_hand;
  if (!hand_indices.empty()) {
    is_hand.assign(cloud.points.size(), 0);
    for (int i : hand_indices) is_hand[static_cast<std::size_t>(i)] = 1;
  }
  std::vector<int> candidates;
  candidates.reserve(user_indices.size());
  for (int i : user_indices) {
    if (!is_hand.empty() && is_hand[static_cast<std::size_t>(i)]) continue;
    if (near && (point(cloud, i) - *near).head<2>().norm() > 0.3f) continue;
    candidates.push_back(i);
  }
  if (candidates.size() < 5) return false;
  const Eigen::Vector3f top = topPoint(cloud, candidates);
  std::vector<Eigen::Vector3f> cap;
  const float r_cap = static_cast<float>(1.5 * params.head_radius_m);
  for (int i : candidates) {
    const Eigen::Vector3f p = point(cloud, i);
    if (p.z() >= top.z() - params.head_cap_m && (p - top).head<2>().norm() <= r_cap) cap.push_back(p);
  }
  if (cap.size() < 5) return false;
  // Fixed-radius sphere fit, from the cap's centroid pushed away from the camera and down.
  const float r = static_cast<float>(params.head_radius_m);
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const Eigen::Vector3f& p : cap) mean += p;
  mean /= static_cast<float>(cap.size());
  Eigen::Vector3f c = mean + 0.5f * r * (mean - p_BaseCamera_m).normalized();
  c.z() = std::min(c.z(), top.z() - r);
  for (int it = 0; it < 8; ++it) {
    Eigen::Matrix3f JtJ = Eigen::Matrix3f::Zero();
    Eigen::Vector3f Jtr = Eigen::Vector3f::Zero();
    for (const Eigen::Vector3f& p : cap) {
      const Eigen::Vector3f diff = p - c;
      const float dist = diff.norm();
      if (dist < 1e-6f) continue;
      const Eigen::Vector3f J = -diff / dist;  // d residual / d c
      const float res = dist - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector3f step = -(JtJ + 1e-6f * Eigen::Matrix3f::Identity()).ldlt().solve(Jtr);
    c += step;
    if (step.norm() < 1e-5f) break;
  }
  if (!c.allFinite()) return false;
  p_BaseHead_m = c;
  return true;
}

}  // namespace hwall::tracking
