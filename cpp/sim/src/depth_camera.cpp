#include "hwall/sim/depth_camera.hpp"

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/CapsuleShape.hpp>
#include <dart/dynamics/CylinderShape.hpp>
#include <dart/dynamics/EllipsoidShape.hpp>
#include <dart/dynamics/PlaneShape.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/SimpleFrame.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/SphereShape.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace hwall::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

bool toPrimitive(const dart::dynamics::Shape& shape, const Eigen::Isometry3d& X_WorldShape, RayPrimitive& p) {
  using namespace dart::dynamics;
  p.X_WorldShape = X_WorldShape;
  if (shape.is<BoxShape>()) {
    p.type = RayPrimitive::Type::Box;
    p.half = 0.5 * static_cast<const BoxShape&>(shape).getSize();
  } else if (shape.is<SphereShape>()) {
    p.type = RayPrimitive::Type::Sphere;
    p.half = Eigen::Vector3d::Constant(static_cast<const SphereShape&>(shape).getRadius());
  } else if (shape.is<CylinderShape>()) {
    const auto& c = static_cast<const CylinderShape&>(shape);
    p.type = RayPrimitive::Type::Cylinder;
    p.half = Eigen::Vector3d(c.getRadius(), c.getRadius(), 0.5 * c.getHeight());
  } else if (shape.is<CapsuleShape>()) {
    const auto& c = static_cast<const CapsuleShape&>(shape);
    p.type = RayPrimitive::Type::Capsule;
    p.half = Eigen::Vector3d(c.getRadius(), c.getRadius(), 0.5 * c.getHeight());
  } else if (shape.is<EllipsoidShape>()) {
    p.type = RayPrimitive::Type::Ellipsoid;
    p.half = 0.5 * static_cast<const EllipsoidShape&>(shape).getDiameters();
  } else if (shape.is<PlaneShape>()) {
    const auto& c = static_cast<const PlaneShape&>(shape);
    p.type = RayPrimitive::Type::Plane;
    p.half = c.getNormal().normalized();
    p.plane_offset = c.getOffset();
  } else {
    return false;
  }
  return true;
}

// Ray o + t d (shape frame, d not normalised) against a primitive; on a hit nearer than
// t_best, returns true with t and the (unnormalised) outward normal n at the hit.
// Templated on the scalar: the camera runs them in float (depths of a few metres need no more).
template <typename S>
using V3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
struct Hit {
  S t;
  V3<S> n;
};

template <typename S>
__attribute__((always_inline)) inline bool hitSphere(const V3<S>& o, const V3<S>& d, S r, S t_best, Hit<S>& hit) {
  const S a = d.squaredNorm(), b = o.dot(d), c = o.squaredNorm() - r * r;
  const S disc = b * b - a * c;
  if (disc < S(0)) return false;
  const S t = (-b - std::sqrt(disc)) / a;
  if (t <= S(0) || t >= t_best) return false;
  hit.t = t;
  hit.n = o + t * d;
  return true;
}

// Side of a z-aligned cylinder of radius r, |z| <= h.
template <typename S>
__attribute__((always_inline)) inline bool hitCylinderSide(const V3<S>& o, const V3<S>& d, S r, S h, S t_best,
                            Hit<S>& hit) {
  const S a = d.x() * d.x() + d.y() * d.y();
  if (a < S(1e-18)) return false;
  const S b = o.x() * d.x() + o.y() * d.y();
  const S c = o.x() * o.x() + o.y() * o.y() - r * r;
  const S disc = b * b - a * c;
  if (disc < S(0)) return false;
  const S t = (-b - std::sqrt(disc)) / a;
  if (t <= S(0) || t >= t_best) return false;
  const S z = o.z() + t * d.z();
  if (std::abs(z) > h) return false;
  hit.t = t;
  hit.n = V3<S>(o.x() + t * d.x(), o.y() + t * d.y(), S(0));
  return true;
}

template <typename S>
inline bool hitCylinder(const V3<S>& o, const V3<S>& d, S r, S h, S t_best,
                        Hit<S>& hit) {
  bool any = hitCylinderSide(o, d, r, h, t_best, hit);
  if (std::abs(d.z()) > S(1e-12)) {
    for (const S zc : {h, -h}) {
      const S t = (zc - o.z()) / d.z();
      const S best = any ? hit.t : t_best;
      if (t <= S(0) || t >= best) continue;
      const S x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y > r * r) continue;
      hit.t = t;
      hit.n = V3<S>(S(0), S(0), zc > 0 ? S(1) : -S(1));
      any = true;
    }
  }
  return any;
}

template <typename S>
inline bool hitCapsule(const V3<S>& o, const V3<S>& d, S r, S h, S t_best,
                       Hit<S>& hit) {
  bool any = hitCylinderSide(o, d, r, h, t_best, hit);
  for (const S zc : {h, -h}) {
    const V3<S> oc(o.x(), o.y(), o.z() - zc);
    if (hitSphere(oc, d, r, any ? hit.t : t_best, hit)) any = true;
  }
  return any;
}

template <typename S>
inline bool hitEllipsoid(const V3<S>& o, const V3<S>& d, const V3<S>& semi,
                         S t_best, Hit<S>& hit) {
  const V3<S> inv = semi.cwiseInverse();
  if (!hitSphere<S>(o.cwiseProduct(inv), d.cwiseProduct(inv), S(1), t_best, hit)) return false;
  hit.n = (o + hit.t * d).cwiseProduct(inv).cwiseProduct(inv);
  return true;
}

template <typename S>
inline bool hitPlane(const V3<S>& o, const V3<S>& d, const V3<S>& n, S offset,
                     S t_best, Hit<S>& hit) {
  const S nd = n.dot(d);
  if (std::abs(nd) < S(1e-12)) return false;
  const S t = (offset - n.dot(o)) / nd;
  if (t <= S(0) || t >= t_best) return false;
  hit.t = t;
  hit.n = n;
  return true;
}

}  // namespace

std::vector<RayPrimitive> collectRayPrimitives(const dart::simulation::World& world,
                                               const std::set<std::string>& invisible_names, int* skipped) {
  std::vector<RayPrimitive> out;
  int n_skipped = 0;
  int id = 0;
  auto add = [&](const dart::dynamics::ShapeFrame& frame) {
    const dart::dynamics::VisualAspect* visual = frame.getVisualAspect();
    if (!visual || visual->isHidden() || !frame.getShape()) return;
    RayPrimitive p;
    p.id = id++;
    if (toPrimitive(*frame.getShape(), frame.getWorldTransform(), p)) {
      out.push_back(p);
    } else {
      ++n_skipped;
    }
  };
  for (std::size_t s = 0; s < world.getNumSkeletons(); ++s) {
    const dart::dynamics::SkeletonPtr skeleton = world.getSkeleton(s);
    if (invisible_names.count(skeleton->getName())) continue;
    for (std::size_t b = 0; b < skeleton->getNumBodyNodes(); ++b) {
      const dart::dynamics::BodyNode* body = skeleton->getBodyNode(b);
      if (invisible_names.count(body->getName())) continue;
      for (std::size_t k = 0; k < body->getNumShapeNodes(); ++k) {
        const dart::dynamics::ShapeNode* node = body->getShapeNode(k);
        if (invisible_names.count(node->getName())) continue;
        add(*node);
      }
    }
  }
  for (std::size_t f = 0; f < world.getNumSimpleFrames(); ++f) {
    const dart::dynamics::SimpleFramePtr frame = world.getSimpleFrame(f);
    if (invisible_names.count(frame->getName())) continue;
    add(*frame);
  }
  if (skipped) *skipped = n_skipped;
  return out;
}

Eigen::Isometry3d cameraLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) throw std::invalid_argument("cameraLookAt: the camera cannot look straight up or down");
  x.normalize();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = z.cross(x);
  X.linear().col(2) = z;
  X.translation() = eye;
  return X;
}

Eigen::Isometry3d defaultKinectPose() {
  // Robot base above the world origin, user area along +x; the board is held 0.5-0.9 m in
  // front of the base, the user stands 1.2-2 m out. From here that area is 2-3 m away, the
  // middle of the Kinect's range, where its noise is 4-10 mm.
  return cameraLookAt(Eigen::Vector3d(-0.8, 0.7, 1.9), Eigen::Vector3d(1.3, 0.0, 1.1));
}

Eigen::Matrix3d R_CameraLinkOptical() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();  // optical x = right = -link y
  R.col(1) = -Eigen::Vector3d::UnitZ();  // optical y = down
  R.col(2) = Eigen::Vector3d::UnitX();   // optical z = forward
  return R;
}

DepthCamera::DepthCamera(DepthCameraParams params, Eigen::Isometry3d X_WorldCamera)
    : params_(std::move(params)), X_WorldCamera_(X_WorldCamera) {
  const DepthCameraParams& p = params_;
  if (p.width <= 0 || p.height <= 0) throw std::invalid_argument("DepthCamera: width and height must be > 0");
  if (!(p.hfov_deg > 0 && p.hfov_deg < 170 && p.vfov_deg > 0 && p.vfov_deg < 170)) {
    throw std::invalid_argument("DepthCamera: hfov_deg and vfov_deg must be within (0, 170)");
  }
  if (!(p.min_range_m > 0 && p.max_range_m > p.min_range_m)) {
    throw std::invalid_argument("DepthCamera: need 0 < min_range_m < max_range_m");
  }
  if (p.lateral_sigma_px < 0 || p.sigma_a_m < 0 || p.sigma_b_per_m < 0) {
    throw std::invalid_argument("DepthCamera: noise parameters must be >= 0");
  }
  fx_ = 0.5 * p.width / std::tan(0.5 * p.hfov_deg * kPi / 180.0);
  fy_ = 0.5 * p.height / std::tan(0.5 * p.vfov_deg * kPi / 180.0);
  cx_ = 0.5 * (p.width - 1);
  cy_ = 0.5 * (p.height - 1);
  reseed(p.seed);
}

void DepthCamera::reseed(std::uint64_t seed) {
  params_.seed = seed;
  const std::size_t n = static_cast<std::size_t>(params_.width) * params_.height;
  // A power of two >= 3 draws per pixel, and >= the 4096-entry blocks that render() scrambles
  // within, so that one frame's draws are distinct entries.
  std::size_t size = 4096;
  while (size < 3 * n) size <<= 1;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  normals_.resize(size);
  for (float& x : normals_) x = normal(rng);
  rng_state_ = seed ^ 0xD1B54A32D192ED03ull;
}

void DepthCamera::render(const dart::simulation::World& world, DepthCloud& out) {
  render(collectRayPrimitives(world, params_.invisible_names, &skipped_), out);
}

namespace {

// One primitive prepared for this frame: the camera origin and the ray-direction basis in the
// shape frame (ray of pixel (x, y) in the camera: (x, y, 1); in the shape: A x + B y + C), the
// image rectangle to scan, and for boxes one visible face.
struct Job {
  RayPrimitive::Type type;
  int face_axis = 0;     // boxes: the face's axis, sign and the box's half extents
  double face_sign = 1;  //
  Eigen::Vector3d o, A, B, C, half;
  double plane_offset = 0;
  int u0, u1, v0, v1;
  double z_near;  // nearest depth of its bounding box, for front-to-back order
  int id;
};

}  // namespace

void DepthCamera::render(const std::vector<RayPrimitive>& primitives, DepthCloud& out) {
  const DepthCameraParams& p = params_;
  const int W = p.width, H = p.height;
  const std::size_t N = static_cast<std::size_t>(W) * H;
  z_true_.assign(N, std::numeric_limits<float>::infinity());
  cos_incidence_.resize(N);  // squared cosine of the incidence angle; read only where hit
  hit_id_.assign(N, -1);
  jitter_u_.resize(N);
  jitter_v_.resize(N);

  // This frame's read of the normal table: a random offset, and the index XOR-scrambled within
  // blocks of 4096 so that a frame is not a shifted copy of another; reads stay cache-local.
  const std::size_t mask = normals_.size() - 1;
  const std::size_t offset = splitmix64(rng_state_) & mask;
  const std::size_t scramble = splitmix64(rng_state_) & 4095u;
  const float* table = normals_.data();
  auto normalAt = [&](std::size_t k) { return table[(offset + (k ^ scramble)) & mask]; };

  // Ray of pixel i in the camera frame: (x_i, y_i, 1), so the ray parameter is the depth z.
  const bool noisy = p.noise && p.lateral_sigma_px > 0.0;
  const float clamp_px = static_cast<float>(3.0 * p.lateral_sigma_px);
  const float sigma_px = static_cast<float>(p.lateral_sigma_px);
  const float inv_fx = static_cast<float>(1.0 / fx_), inv_fy = static_cast<float>(1.0 / fy_);
  std::vector<float> x_of_u(W);
  for (int u = 0; u < W; ++u) x_of_u[u] = static_cast<float>((u - cx_) / fx_);
  for (int v = 0; v < H; ++v) {
    const float y_nominal = static_cast<float>((v - cy_) / fy_);
    const std::size_t row = static_cast<std::size_t>(v) * W;
    if (!noisy) {
      for (int u = 0; u < W; ++u) {
        jitter_u_[row + u] = x_of_u[u];
        jitter_v_[row + u] = y_nominal;
      }
      continue;
    }
    for (int u = 0; u < W; ++u) {
      const std::size_t i = row + u;
      const float du = std::min(clamp_px, std::max(-clamp_px, sigma_px * normalAt(3 * i)));
      const float dv = std::min(clamp_px, std::max(-clamp_px, sigma_px * normalAt(3 * i + 1)));
      jitter_u_[i] = x_of_u[u] + du * inv_fx;
      jitter_v_[i] = y_nominal + dv * inv_fy;
    }
  }
  const int pad = noisy ? static_cast<int>(std::ceil(clamp_px)) + 1 : 1;

  // Prepare the jobs: transform into the camera, cull to an image rectangle.
  const Eigen::Isometry3d X_CameraWorld = X_WorldCamera_.inverse();
  constexpr double kNear = 1e-3;
  std::vector<Job> jobs;
  jobs.reserve(primitives.size() + 8);
  // Image rectangle of the convex hull of `points` (camera frame), clipped at the near plane;
  // false if nothing of it is in front of the camera or it is all beyond the range.
  auto rectOf = [&](const Eigen::Vector3d* pts, int n, const int (*edges)[2], int n_edges, Job& job) {
    double z_min = kInf;
    for (int c = 0; c < n; ++c) z_min = std::min(z_min, pts[c].z());
    if (z_min > p.max_range_m) return false;  // beyond range: invisible, hides only invisible things
    double x_lo = kInf, x_hi = -kInf, y_lo = kInf, y_hi = -kInf;
    bool any = false;
    auto include = [&](const Eigen::Vector3d& q) {
      x_lo = std::min(x_lo, q.x() / q.z());
      x_hi = std::max(x_hi, q.x() / q.z());
      y_lo = std::min(y_lo, q.y() / q.z());
      y_hi = std::max(y_hi, q.y() / q.z());
      any = true;
    };
    for (int c = 0; c < n; ++c) {
      if (pts[c].z() > kNear) include(pts[c]);
    }
    for (int e = 0; e < n_edges; ++e) {  // edges that cross the near plane
      const Eigen::Vector3d& a = pts[edges[e][0]];
      const Eigen::Vector3d& b = pts[edges[e][1]];
      if ((a.z() > kNear) != (b.z() > kNear)) include(a + (kNear - a.z()) / (b.z() - a.z()) * (b - a));
    }
    if (!any) return false;  // behind the camera
    const double big = 1e6;  // guards the int conversion of nearly-grazing projections
    job.u0 = std::max(0, static_cast<int>(std::floor(std::max(-big, fx_ * x_lo + cx_))) - pad);
    job.u1 = std::min(W - 1, static_cast<int>(std::ceil(std::min(big, fx_ * x_hi + cx_))) + pad);
    job.v0 = std::max(0, static_cast<int>(std::floor(std::max(-big, fy_ * y_lo + cy_))) - pad);
    job.v1 = std::min(H - 1, static_cast<int>(std::ceil(std::min(big, fy_ * y_hi + cy_))) + pad);
    job.z_near = std::max(z_min, 0.0);
    return job.u0 <= job.u1 && job.v0 <= job.v1;
  };
  static const int kBoxEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                       {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  static const int kQuadEdges[4][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}};
  for (const RayPrimitive& prim : primitives) {
    const Eigen::Isometry3d X_CS = X_CameraWorld * prim.X_WorldShape;
    const Eigen::Matrix3d Rt = X_CS.linear().transpose();
    Job job;
    job.type = prim.type;
    job.o = -Rt * X_CS.translation();  // camera origin in the shape frame
    job.A = Rt.col(0);
    job.B = Rt.col(1);
    job.C = Rt.col(2);
    job.half = prim.half;
    job.plane_offset = prim.plane_offset;
    job.id = prim.id;
    if (prim.type == RayPrimitive::Type::Plane) {
      job.u0 = 0, job.u1 = W - 1, job.v0 = 0, job.v1 = H - 1;
      job.z_near = 0.0;
      jobs.push_back(job);
      continue;
    }
    if (prim.type == RayPrimitive::Type::Box) {
      // A box seen from outside: the ray enters through one of the (at most 3) faces that face
      // the camera; each is a rectangle with its own, tighter, image rectangle.
      for (int k = 0; k < 3; ++k) {
        if (std::abs(job.o[k]) <= prim.half[k]) continue;
        job.face_axis = k;
        job.face_sign = job.o[k] > 0 ? 1.0 : -1.0;
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        Eigen::Vector3d corners[4];
        for (int c = 0; c < 4; ++c) {
          Eigen::Vector3d q;
          q[k] = job.face_sign * prim.half[k];
          q[a] = (c & 1) ? prim.half[a] : -prim.half[a];
          q[b] = (c & 2) ? prim.half[b] : -prim.half[b];
          corners[c] = X_CS * q;
        }
        if (rectOf(corners, 4, kQuadEdges, 4, job)) jobs.push_back(job);
      }
      continue;
    }
    Eigen::Vector3d box = prim.half;
    if (prim.type == RayPrimitive::Type::Capsule) box.z() += prim.half.x();
    Eigen::Vector3d corners[8];
    for (int c = 0; c < 8; ++c) {
      corners[c] = X_CS * Eigen::Vector3d((c & 1) ? box.x() : -box.x(), (c & 2) ? box.y() : -box.y(),
                                          (c & 4) ? box.z() : -box.z());
    }
    if (rectOf(corners, 8, kBoxEdges, 12, job)) jobs.push_back(job);
  }
  // Front to back: far shapes then mostly fail the depth test before any work on the hit.
  std::sort(jobs.begin(), jobs.end(), [](const Job& a, const Job& b) { return a.z_near < b.z_near; });

  float* z_buf = z_true_.data();
  float* cos2_buf = cos_incidence_.data();
  int* id_buf = hit_id_.data();
  const float* ju = jitter_u_.data();
  const float* jv = jitter_v_.data();
  // Scans a job's rectangle with `hit(d, t_best, t, n)`. The ray direction is written out by
  // hand: this is the inner loop of the camera (about 2 rays per pixel in a room).
  auto scan = [&](const Job& job, auto&& hit) {
    const Eigen::Vector3f A = job.A.cast<float>(), B = job.B.cast<float>(), C = job.C.cast<float>();
    for (int v = job.v0; v <= job.v1; ++v) {
      const std::size_t row = static_cast<std::size_t>(v) * W;
      for (int u = job.u0; u <= job.u1; ++u) {
        const std::size_t i = row + u;
        const float x = ju[i], y = jv[i];
        const Eigen::Vector3f d(A.x() * x + B.x() * y + C.x(), A.y() * x + B.y() * y + C.y(),
                                A.z() * x + B.z() * y + C.z());
        Hit<float> h;
        if (!hit(d, z_buf[i], h)) continue;
        z_buf[i] = h.t;
        const float nd = h.n.dot(d);
        cos2_buf[i] = nd * nd / (h.n.squaredNorm() * d.squaredNorm());
        id_buf[i] = job.id;
      }
    }
  };
  for (const Job& job : jobs) {
    const Eigen::Vector3f o = job.o.cast<float>();
    const Eigen::Vector3f half = job.half.cast<float>();
    switch (job.type) {
      case RayPrimitive::Type::Box: {
        // A face: written out per component (a runtime axis index into a vector would keep the
        // ray direction in memory); this is most of the pixels of a room.
        const int k = job.face_axis, a = (k + 1) % 3, b = (k + 2) % 3;
        const float sign = static_cast<float>(job.face_sign);
        const float face_minus_o = sign * half[k] - o[k];
        const float ha = half[a], hb = half[b], oa = o[a], ob = o[b];
        const float ak = static_cast<float>(job.A[k]), bk = static_cast<float>(job.B[k]), ck = static_cast<float>(job.C[k]);
        const float aa = static_cast<float>(job.A[a]), ba = static_cast<float>(job.B[a]), ca = static_cast<float>(job.C[a]);
        const float ab = static_cast<float>(job.A[b]), bb = static_cast<float>(job.B[b]), cb = static_cast<float>(job.C[b]);
        for (int v = job.v0; v <= job.v1; ++v) {
          const std::size_t row = static_cast<std::size_t>(v) * W;
          for (int u = job.u0; u <= job.u1; ++u) {
            const std::size_t i = row + u;
            const float x = ju[i], y = jv[i];
            const float dk = ak * x + bk * y + ck;
            if (dk * sign >= 0.0f) continue;  // moving away from the face
            const float t = face_minus_o / dk;
            if (t >= z_buf[i]) continue;
            const float da = aa * x + ba * y + ca, db = ab * x + bb * y + cb;
            if (std::abs(oa + t * da) > ha || std::abs(ob + t * db) > hb) continue;
            z_buf[i] = t;
            cos2_buf[i] = dk * dk / (dk * dk + da * da + db * db);
            id_buf[i] = job.id;
          }
        }
        break;
      }
      case RayPrimitive::Type::Sphere:
        scan(job, [&](const Eigen::Vector3f& d, float t_best, Hit<float>& h) {
          return hitSphere<float>(o, d, half.x(), t_best, h);
        });
        break;
      case RayPrimitive::Type::Cylinder:
        scan(job, [&](const Eigen::Vector3f& d, float t_best, Hit<float>& h) {
          return hitCylinder<float>(o, d, half.x(), half.z(), t_best, h);
        });
        break;
      case RayPrimitive::Type::Capsule:
        scan(job, [&](const Eigen::Vector3f& d, float t_best, Hit<float>& h) {
          return hitCapsule<float>(o, d, half.x(), half.z(), t_best, h);
        });
        break;
      case RayPrimitive::Type::Ellipsoid:
        scan(job, [&](const Eigen::Vector3f& d, float t_best, Hit<float>& h) {
          return hitEllipsoid<float>(o, d, half, t_best, h);
        });
        break;
      case RayPrimitive::Type::Plane: {
        const float plane_offset = static_cast<float>(job.plane_offset);
        scan(job, [&](const Eigen::Vector3f& d, float t_best, Hit<float>& h) {
          return hitPlane<float>(o, d, half, plane_offset, t_best, h);
        });
        break;
      }
    }
  }

  // Dropouts, range, noise.
  out.width = W;
  out.height = H;
  out.points.resize(N);
  out.num_valid = 0;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float cos_graze = static_cast<float>(std::cos(p.grazing_max_deg * kPi / 180.0));
  const float cos2_graze = cos_graze * cos_graze;
  const float rel = static_cast<float>(p.edge_jump_rel);
  auto discontinuous = [&](float a, float b) {
    // inf (nothing hit) next to a surface is an edge; two infs are not.
    const float m = std::min(a, b);
    return m != std::numeric_limits<float>::infinity() && std::abs(a - b) > rel * m;
  };
  const float min_z = static_cast<float>(p.min_range_m), max_z = static_cast<float>(p.max_range_m);
  const float sa = static_cast<float>(p.sigma_a_m), sb = static_cast<float>(p.sigma_b_per_m),
              sc = static_cast<float>(p.sigma_c_m);
  const float fcx = static_cast<float>(cx_), fcy = static_cast<float>(cy_);
  for (int v = 0; v < H; ++v) {
    const float y_ray = (static_cast<float>(v) - fcy) * inv_fy;
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const float z = z_buf[i];
      // A pixel next to a depth discontinuity (either side) returns nothing.
      const bool edge = (u > 0 && discontinuous(z, z_buf[i - 1])) || (u + 1 < W && discontinuous(z, z_buf[i + 1])) ||
                        (v > 0 && discontinuous(z, z_buf[i - W])) || (v + 1 < H && discontinuous(z, z_buf[i + W]));
      if (!(z >= min_z && z <= max_z) || edge || cos2_buf[i] < cos2_graze) {
        out.points[i] = Eigen::Vector3f(nan, nan, nan);
        continue;
      }
      float zn = z;
      if (p.noise) zn += (sa + sb * (z - sc) * (z - sc)) * normalAt(3 * i + 2);
      out.points[i] = Eigen::Vector3f((static_cast<float>(u) - fcx) * inv_fx * zn, y_ray * zn, zn);
      ++out.num_valid;
    }
  }
  for (float& z : z_true_) {  // trueDepth(): NaN = nothing hit
    if (z == std::numeric_limits<float>::infinity()) z = nan;
  }
}

}  // namespace hwall::sim
