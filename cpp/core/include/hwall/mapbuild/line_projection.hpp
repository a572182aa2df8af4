// The map builder's Gauss-Newton projection of a configuration onto a map line (offline; no ROS).
//
// A map line (docs/map_format.md, docs/map_builder.md) is the set of configurations that put
// the panel origin p on the plane n . p = d at height p_z = z with the board's normal z_P
// exactly n, where, in the base frame, n = (cos g, sin g, 0), t = (-sin g, cos g, 0),
// up = (0, 0, 1) for the yaw g. Constraint rows (all zero on the line):
//     n . p - d,  p_z - z,  z_P . t,  z_P . up,  [roll fixed] x_P . up,  [s given] t . p - s
// with the inequalities z_P . n > 0, [roll fixed] y_P . up > 0 (the equalities' other
// solutions face the wrong way) and, keep-behind-the-wall, n . c_m + r_m <= d - margin for
// every arm sphere m (centre c_m, radius r_m). s = t . p is the position along the line.
//
// LineProjector::project moves one configuration onto its line by damped least-norm
// Gauss-Newton steps within the joint limits: a joint at a limit that the step pushes outward
// is held and the step recomputed without it; a sphere in front of its limit is an equality
// row at the limit (active set); steps are capped at kMaxStepRad per joint. A configuration
// it calls feasible is a *feasible point* of the line, the builder's certificate that its s is
// reachable: every equality within kFeasibleTol, every inequality met, limits held.
//
// This is the C++ form of hwall_py/mapbuild/projection.py's numpy reference (the same
// algorithm row for row: iterations, tolerances, the give-up rule of local projections, the
// clamped Cholesky of the least-norm step); tests/python/test_line_projection.py compares them.
// Kinematics: the chain's KDL segments (model/chain_kinematics.hpp), the runtime's model.
#pragma once

#include <Eigen/Core>
#include <kdl/chain.hpp>

#include <memory>
#include <optional>
#include <vector>

#include "hwall/model/chain_kinematics.hpp"

namespace hwall::mapbuild {

// A sphere bounding part of an arm link's collision geometry (keep-behind-the-wall).
struct LineSphere {
  int frame = 0;                    // chain frame index (RobotModel::frameNames()) of its link
  Eigen::Vector3d center_Frame_m;   // centre in that frame
  double radius_m = 0.0;
};

// What every line of one map shares.
struct LineProjectionSettings {
  Eigen::VectorXd lower_rad;  // joint limits (already shrunk by the map's joint margin)
  Eigen::VectorXd upper_rad;
  bool roll_free = false;     // false: the panel's x axis is horizontal too (roll fixed)
  std::optional<double> behind_wall_margin_m;  // none: the arm may reach through the wall plane
  std::vector<LineSphere> spheres;             // used only with behind_wall_margin_m
};

struct LineTarget {
  double yaw_rad = 0.0;
  double d_m = 0.0;
  double z_m = 0.0;
  std::optional<double> s_m;  // given: the projection also fixes t . p = s
};

struct ProjectionOptions {
  int iterations = 10;
  // Only the board's orientation rows (is the orientation possible at all?), no spheres.
  bool orientation_only = false;
  // The start is near its target (a few cm): a configuration still off by more than
  // kGiveUpError after kGiveUpIteration iterations is given up (not feasible).
  bool local = false;
};

struct ProjectionOutcome {
  double s_m = 0.0;       // t . p of the final configuration (NaN if it is not finite)
  bool feasible = false;  // a feasible point of the line (see the file comment)
};

class LineProjector {
 public:
  static constexpr double kFeasibleTol = 1e-9;   // max |equality| of a feasible point (m, or unitless)
  static constexpr double kConvergedTol = 1e-10; // iterations stop below this
  static constexpr double kMaxStepRad = 0.8;     // per joint and step
  static constexpr double kDamping = 1e-10;      // mu of (J J^T + mu I)
  static constexpr double kMinPivot = 1e-12;     // Cholesky pivots are held at least here
  static constexpr double kAtLimitRad = 1e-12;   // a joint this close to a limit is at it
  static constexpr int kGiveUpIteration = 4;
  static constexpr double kGiveUpError = 1e-3;

  // Throws std::invalid_argument naming the problem: limits of the wrong size or not
  // lower < upper, a sphere frame that is not on the chain, a non-finite margin or radius.
  LineProjector(std::shared_ptr<const KDL::Chain> chain, LineProjectionSettings settings);

  int numJoints() const { return dof_; }
  const LineProjectionSettings& settings() const { return settings_; }

  // Moves q (numJoints() values, rad; clipped to the limits first) onto the line `target`,
  // in place. Never allocates. A start with a NaN or infinite entry is not feasible.
  ProjectionOutcome project(Eigen::Ref<Eigen::VectorXd> q, const LineTarget& target, const ProjectionOptions& options);

 private:
  // Rows at q into r_ (and J_ with_jacobian); m_ rows, of which the first m_equalities_ are
  // the line's equalities and the rest active sphere rows. False if q is not finite.
  bool evaluate(const Eigen::Ref<const Eigen::VectorXd>& q, const LineTarget& target, bool orientation_only,
                bool with_jacobian);
  bool judge() const;
  // step_ = -J^T (J J^T + mu I)^-1 r for the first m_ rows of J_ and r_.
  void minNormStep();

  std::shared_ptr<const KDL::Chain> chain_;
  LineProjectionSettings settings_;
  int dof_;
  bool wall_;
  model::ChainKinematics kinematics_;
  // Workspace, sized once: rows (at most 6 + spheres) x joints.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J_;
  Eigen::VectorXd r_;
  Eigen::MatrixXd L_;
  Eigen::VectorXd y_;
  Eigen::VectorXd x_;
  Eigen::VectorXd step_;
  std::vector<bool> blocked_;
  int m_ = 0;
  int m_equalities_ = 0;
  double s_ = 0.0;
  double orientation_margin_[2] = {0.0, 0.0};  // z_P . n, [roll fixed] y_P . up: both > 0
  int orientation_inequalities_ = 0;
  double max_sphere_value_ = 0.0;  // max_m n . c_m + r_m - (d - margin): <= 0 behind the wall
  bool spheres_now_ = false;
};

}  // namespace hwall::mapbuild
