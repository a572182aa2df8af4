#include "hwall/mapbuild/line_projection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace hwall::mapbuild {

namespace {

inline double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

inline void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

}  // namespace

LineProjector::LineProjector(std::shared_ptr<const KDL::Chain> chain, LineProjectionSettings settings)
    : chain_(std::move(chain)), settings_(std::move(settings)) {
  if (!chain_) throw std::invalid_argument("LineProjector: no chain given");
  dof_ = static_cast<int>(chain_->getNrOfJoints());
  const int frames = static_cast<int>(chain_->getNrOfSegments()) + 1;
  if (settings_.lower_rad.size() != dof_ || settings_.upper_rad.size() != dof_) {
    throw std::invalid_argument("LineProjector: the joint limits have " + std::to_string(settings_.lower_rad.size()) +
                                " and " + std::to_string(settings_.upper_rad.size()) + " entries; the chain has " +
                                std::to_string(dof_) + " moving joints (give one limit per joint)");
  }
  for (int j = 0; j < dof_; ++j) {
    if (!(settings_.lower_rad[j] < settings_.upper_rad[j])) {
      throw std::invalid_argument("LineProjector: joint " + std::to_string(j) + ": lower limit " +
                                  std::to_string(settings_.lower_rad[j]) + " is not below upper limit " +
                                  std::to_string(settings_.upper_rad[j]) + " (check the limits and the joint margin)");
    }
  }
  if (settings_.behind_wall_margin_m && !std::isfinite(*settings_.behind_wall_margin_m)) {
    throw std::invalid_argument("LineProjector: the behind-wall margin is not finite (give metres, or none)");
  }
  for (std::size_t m = 0; m < settings_.spheres.size(); ++m) {
    const LineSphere& sphere = settings_.spheres[m];
    if (sphere.frame < 0 || sphere.frame >= frames) {
      throw std::invalid_argument("LineProjector: sphere " + std::to_string(m) + " is on frame " +
                                  std::to_string(sphere.frame) + ", not a chain frame index (0 .. " +
                                  std::to_string(frames - 1) + ")");
    }
    if (!std::isfinite(sphere.radius_m) || sphere.radius_m < 0.0 || !sphere.center_Frame_m.allFinite()) {
      throw std::invalid_argument("LineProjector: sphere " + std::to_string(m) +
                                  " has a negative or non-finite radius or centre");
    }
  }
  wall_ = settings_.behind_wall_margin_m.has_value();
  kinematics_ = model::ChainKinematics(*chain_);
  const int max_rows = 6 + static_cast<int>(settings_.spheres.size());
  J_.resize(max_rows, dof_);
  r_.resize(max_rows);
  L_.resize(max_rows, max_rows);
  y_.resize(max_rows);
  x_.resize(max_rows);
  step_.resize(dof_);
  blocked_.assign(static_cast<std::size_t>(dof_), false);
}

bool LineProjector::evaluate(const Eigen::Ref<const Eigen::VectorXd>& q, const LineTarget& target, bool orientation_only,
                             bool with_jacobian) {
  if (!model::computeChainKinematics(*chain_, q.data(), with_jacobian, kinematics_)) return false;
  const KDL::Frame& X_BasePanel = kinematics_.X_BaseFrame.back();
  const double p[3] = {X_BasePanel.p(0), X_BasePanel.p(1), X_BasePanel.p(2)};
  const double x_P[3] = {X_BasePanel.M(0, 0), X_BasePanel.M(1, 0), X_BasePanel.M(2, 0)};
  const double y_P[3] = {X_BasePanel.M(0, 1), X_BasePanel.M(1, 1), X_BasePanel.M(2, 1)};
  const double z_P[3] = {X_BasePanel.M(0, 2), X_BasePanel.M(1, 2), X_BasePanel.M(2, 2)};
  const double c = std::cos(target.yaw_rad), sn = std::sin(target.yaw_rad);
  const double n[3] = {c, sn, 0.0};
  const double t[3] = {-sn, c, 0.0};
  const double up[3] = {0.0, 0.0, 1.0};
  s_ = dot(t, p);
  int m = 0;
  if (!orientation_only) {
    r_[m++] = dot(n, p) - target.d_m;
    r_[m++] = p[2] - target.z_m;
  }
  r_[m++] = dot(t, z_P);
  r_[m++] = z_P[2];
  if (!settings_.roll_free) r_[m++] = x_P[2];
  if (target.s_m) r_[m++] = s_ - *target.s_m;
  m_equalities_ = m;
  orientation_margin_[0] = dot(n, z_P);
  orientation_margin_[1] = y_P[2];
  orientation_inequalities_ = settings_.roll_free ? 1 : 2;

  if (with_jacobian) {
    // Geometric Jacobian: a revolute joint (axis a through o) moves a point x by a x (x - o)
    // and turns a direction u by a x u, so d(u . v)/dq = a . (u x v) for a fixed v; a
    // prismatic joint moves every point by a and turns nothing.
    double zt[3], zu[3], xu[3];
    cross(z_P, t, zt);
    cross(z_P, up, zu);
    cross(x_P, up, xu);
    for (int j = 0; j < dof_; ++j) {
      const double a[3] = {kinematics_.axis_Base(0, j), kinematics_.axis_Base(1, j), kinematics_.axis_Base(2, j)};
      const bool prismatic = kinematics_.prismatic[static_cast<std::size_t>(j)];
      double Jp[3];
      if (prismatic) {
        Jp[0] = a[0];
        Jp[1] = a[1];
        Jp[2] = a[2];
      } else {
        const double v[3] = {p[0] - kinematics_.point_Base_m(0, j), p[1] - kinematics_.point_Base_m(1, j),
                             p[2] - kinematics_.point_Base_m(2, j)};
        cross(a, v, Jp);
      }
      int row = 0;
      if (!orientation_only) {
        J_(row++, j) = dot(Jp, n);
        J_(row++, j) = Jp[2];
      }
      J_(row++, j) = prismatic ? 0.0 : dot(a, zt);
      J_(row++, j) = prismatic ? 0.0 : dot(a, zu);
      if (!settings_.roll_free) J_(row++, j) = prismatic ? 0.0 : dot(a, xu);
      if (target.s_m) J_(row++, j) = dot(Jp, t);
    }
  }

  spheres_now_ = wall_ && !orientation_only && !settings_.spheres.empty();
  max_sphere_value_ = -std::numeric_limits<double>::infinity();
  if (spheres_now_) {
    const double limit = target.d_m - *settings_.behind_wall_margin_m;
    for (const LineSphere& sphere : settings_.spheres) {
      const KDL::Frame& X_BaseLink = kinematics_.X_BaseFrame[static_cast<std::size_t>(sphere.frame)];
      const KDL::Vector center =
          X_BaseLink * KDL::Vector(sphere.center_Frame_m.x(), sphere.center_Frame_m.y(), sphere.center_Frame_m.z());
      const double c_m[3] = {center(0), center(1), center(2)};
      const double value = dot(c_m, n) + sphere.radius_m - limit;
      max_sphere_value_ = std::max(max_sphere_value_, value);
      if (!(value > 0.0)) continue;
      // Active set: a sphere in front of its limit is an equality row at the limit.
      r_[m] = value;
      if (with_jacobian) {
        for (int j = 0; j < dof_; ++j) {
          double dc_n = 0.0;
          if (kinematics_.joint_frame[static_cast<std::size_t>(j)] <= sphere.frame) {
            const double a[3] = {kinematics_.axis_Base(0, j), kinematics_.axis_Base(1, j), kinematics_.axis_Base(2, j)};
            if (kinematics_.prismatic[static_cast<std::size_t>(j)]) {
              dc_n = dot(a, n);
            } else {
              const double v[3] = {c_m[0] - kinematics_.point_Base_m(0, j), c_m[1] - kinematics_.point_Base_m(1, j),
                                   c_m[2] - kinematics_.point_Base_m(2, j)};
              double dc[3];
              cross(a, v, dc);
              dc_n = dot(dc, n);
            }
          }
          J_(m, j) = dc_n;
        }
      }
      ++m;
    }
  }
  m_ = m;
  return true;
}

bool LineProjector::judge() const {
  for (int i = 0; i < m_equalities_; ++i) {
    if (!(std::abs(r_[i]) <= kFeasibleTol)) return false;
  }
  for (int i = 0; i < orientation_inequalities_; ++i) {
    if (!(orientation_margin_[i] > 0.0)) return false;
  }
  if (spheres_now_ && !(-max_sphere_value_ >= -kFeasibleTol)) return false;
  return true;
}

void LineProjector::minNormStep() {
  // Cholesky of J J^T + mu I written out, each pivot held at >= kMinPivot (mu keeps every pivot
  // >= mu in exact arithmetic; rounding near a singular pose can push one lower: the step then
  // grows large and is capped by the caller). Sums run in the order the numpy reference's do.
  const int m = m_;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j <= i; ++j) {
      double a = 0.0;
      for (int k = 0; k < dof_; ++k) a += J_(i, k) * J_(j, k);
      for (int p = 0; p < j; ++p) a -= L_(i, p) * L_(j, p);
      if (i == j) {
        L_(i, i) = std::sqrt(std::max(a + kDamping, kMinPivot));
      } else {
        L_(i, j) = a / L_(j, j);
      }
    }
  }
  for (int i = 0; i < m; ++i) {
    double v = r_[i];
    for (int p = 0; p < i; ++p) v -= L_(i, p) * y_[p];
    y_[i] = v / L_(i, i);
  }
  for (int i = m - 1; i >= 0; --i) {
    double v = y_[i];
    for (int p = i + 1; p < m; ++p) v -= L_(p, i) * x_[p];
    x_[i] = v / L_(i, i);
  }
  for (int k = 0; k < dof_; ++k) {
    double v = 0.0;
    for (int i = 0; i < m; ++i) v += J_(i, k) * x_[i];
    step_[k] = -v;
  }
}

ProjectionOutcome LineProjector::project(Eigen::Ref<Eigen::VectorXd> q, const LineTarget& target,
                                         const ProjectionOptions& options) {
  if (q.size() != dof_) {
    throw std::invalid_argument("LineProjector::project: q has " + std::to_string(q.size()) + " entries, the chain " +
                                std::to_string(dof_) + " moving joints");
  }
  const Eigen::VectorXd& lo = settings_.lower_rad;
  const Eigen::VectorXd& hi = settings_.upper_rad;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int j = 0; j < dof_; ++j) q[j] = std::min(std::max(q[j], lo[j]), hi[j]);
  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    if (!evaluate(q, target, options.orientation_only, true)) return {nan, false};
    double err = 0.0;
    for (int i = 0; i < m_; ++i) err = std::max(err, std::abs(r_[i]));
    if (err < kConvergedTol) return {s_, judge()};
    if (options.local && iteration >= kGiveUpIteration && err > kGiveUpError) return {s_, false};
    minNormStep();
    // Joints at a limit that the step pushes outward are held, and the step recomputed.
    bool any_blocked = false;
    for (int j = 0; j < dof_; ++j) {
      const bool b = (q[j] <= lo[j] + kAtLimitRad && step_[j] < 0.0) || (q[j] >= hi[j] - kAtLimitRad && step_[j] > 0.0);
      blocked_[static_cast<std::size_t>(j)] = b;
      any_blocked = any_blocked || b;
    }
    if (any_blocked) {
      for (int j = 0; j < dof_; ++j) {
        if (blocked_[static_cast<std::size_t>(j)]) {
          for (int i = 0; i < m_; ++i) J_(i, j) = 0.0;
        }
      }
      minNormStep();
    }
    double big = 0.0;
    for (int j = 0; j < dof_; ++j) big = std::max(big, std::abs(step_[j]));
    const double scale = std::min(1.0, kMaxStepRad / std::max(big, 1e-300));
    for (int j = 0; j < dof_; ++j) q[j] = std::min(std::max(q[j] + step_[j] * scale, lo[j]), hi[j]);
  }
  if (!evaluate(q, target, options.orientation_only, false)) return {nan, false};
  return {s_, judge()};
}

}  // namespace hwall::mapbuild
