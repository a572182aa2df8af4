#include "hwall/tracking/robot_surface.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hwall::tracking {

namespace {

constexpr double kPi = 3.14159265358979323846;

int cells(double length_m, double spacing_m) { return std::max(1, static_cast<int>(std::ceil(length_m / spacing_m))); }

// Samples in the shape's own frame (centred; cylinders along z), appended to p and n.
void sampleShape(const CollisionShape& c, double spacing, std::vector<Eigen::Vector3d>& p,
                 std::vector<Eigen::Vector3d>& n) {
  const Eigen::Vector3d& h = c.half_m;
  switch (c.type) {
    case CollisionShape::Type::Box:
      for (int axis = 0; axis < 3; ++axis) {
        const int b = (axis + 1) % 3, d = (axis + 2) % 3;
        const int nb = cells(2 * h[b], spacing), nd = cells(2 * h[d], spacing);
        for (const double sign : {-1.0, 1.0})
          for (int i = 0; i < nb; ++i)
            for (int j = 0; j < nd; ++j) {
              Eigen::Vector3d q = Eigen::Vector3d::Zero();
              q[axis] = sign * h[axis];
              q[b] = -h[b] + (i + 0.5) * 2 * h[b] / nb;
              q[d] = -h[d] + (j + 0.5) * 2 * h[d] / nd;
              Eigen::Vector3d normal = Eigen::Vector3d::Zero();
              normal[axis] = sign;
              p.push_back(q);
              n.push_back(normal);
            }
      }
      break;
    case CollisionShape::Type::Cylinder: {
      const double r = h.x(), hl = h.z();
      const int nt = cells(2 * kPi * r, spacing), nz = cells(2 * hl, spacing);
      for (int i = 0; i < nt; ++i) {
        const double t = 2 * kPi * (i + 0.5) / nt;
        for (int j = 0; j < nz; ++j) {
          p.emplace_back(r * std::cos(t), r * std::sin(t), -hl + (j + 0.5) * 2 * hl / nz);
          n.emplace_back(std::cos(t), std::sin(t), 0.0);
        }
      }
      const int nr = cells(r, spacing);
      for (const double sign : {-1.0, 1.0})
        for (int k = 0; k < nr; ++k) {
          const double rho = (k + 0.5) * r / nr;
          const int nring = cells(2 * kPi * rho, spacing);
          for (int i = 0; i < nring; ++i) {
            const double t = 2 * kPi * (i + 0.5) / nring;
            p.emplace_back(rho * std::cos(t), rho * std::sin(t), sign * hl);
            n.emplace_back(0.0, 0.0, sign);
          }
        }
      break;
    }
    case CollisionShape::Type::Sphere: {
      const double r = h.x();
      const int count = std::max(8, static_cast<int>(std::ceil(4 * kPi * r * r / (spacing * spacing))));
      const double golden = kPi * (3.0 - std::sqrt(5.0));
      for (int i = 0; i < count; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / count;
        const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
        const Eigen::Vector3d u(rho * std::cos(golden * i), rho * std::sin(golden * i), z);
        p.push_back(r * u);
        n.push_back(u);
      }
      break;
    }
  }
}

}  // namespace

SurfacePoints sampleRobotSurface(const RobotShapes& shapes, const Eigen::VectorXd& q_rad, double spacing_m,
                                 const std::vector<std::string>& exclude_links) {
  if (!(std::isfinite(spacing_m) && spacing_m > 0.0))
    throw std::invalid_argument("sampleRobotSurface: spacing_m must be > 0 (e.g. 0.008 m), got " +
                                std::to_string(spacing_m));
  std::vector<PosedShape> posed;
  // A point 1 mm inside another shape is inside it (a joint's sphere in its cylinder); one on
  // the other's surface (two shapes that share a face) stays.
  shapes.pose(q_rad, -0.001, posed);
  const std::vector<CollisionShape>& all = shapes.shapes();
  std::vector<bool> included(all.size());
  for (std::size_t s = 0; s < all.size(); ++s)
    included[s] = std::find(exclude_links.begin(), exclude_links.end(), all[s].link) == exclude_links.end();
  SurfacePoints out;
  std::vector<Eigen::Vector3d> p, n;
  for (std::size_t s = 0; s < all.size(); ++s) {
    if (!included[s]) continue;
    p.clear();
    n.clear();
    sampleShape(all[s], spacing_m, p, n);
    const Eigen::Isometry3d X_BaseShape = posed[s].X_ShapeBase.inverse().cast<double>();
    for (std::size_t k = 0; k < p.size(); ++k) {
      const Eigen::Vector3f p_Base = (X_BaseShape * p[k]).cast<float>();
      bool inside = false;
      for (std::size_t o = 0; o < all.size() && !inside; ++o)
        inside = o != s && included[o] && posed[o].contains(p_Base);
      if (inside) continue;
      out.p_Base_m.push_back(p_Base);
      out.n_Base.push_back((X_BaseShape.linear() * n[k]).cast<float>());
    }
  }
  return out;
}

SurfacePoints facing(const SurfacePoints& surface, const Eigen::Vector3f& p_BaseEye_m) {
  SurfacePoints out;
  for (std::size_t k = 0; k < surface.size(); ++k) {
    if (surface.n_Base[k].dot(p_BaseEye_m - surface.p_Base_m[k]) <= 0.0f) continue;
    out.p_Base_m.push_back(surface.p_Base_m[k]);
    out.n_Base.push_back(surface.n_Base[k]);
  }
  return out;
}

}  // namespace hwall::tracking
