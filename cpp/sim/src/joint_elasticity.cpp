#include "hwall/sim/joint_elasticity.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hwall::sim {

double springTorque_Nm(double stiffness_Nm_rad, double damping_Nm_s_rad, double theta_rad, double thetadot_rad_s,
                       double q_rad, double qdot_rad_s) {
  return stiffness_Nm_rad * (theta_rad - q_rad) + damping_Nm_s_rad * (thetadot_rad_s - qdot_rad_s);
}

double motorVelocityAfterStep(const MotorStep& m) {
  // B (v' - v) / dt = tau_d - tau_s - d v' - f_c
  const double a = m.inertia_kg_m2 + m.dt_s * m.viscous_Nm_s_rad;
  const double free = (m.inertia_kg_m2 * m.thetadot_rad_s + m.dt_s * (m.tau_drive_Nm - m.tau_spring_Nm)) / a;
  // Dry friction: it can stop the motor within the step (stick) or only slow it (slip).
  const double friction_dv = m.dt_s * m.coulomb_Nm / a;
  if (std::abs(free) <= friction_dv) return 0.0;
  return free - std::copysign(friction_dv, free);
}

double lockedLinkMotorFrequency_Hz(double stiffness_Nm_rad, double apparent_inertia_kg_m2) {
  return std::sqrt(stiffness_Nm_rad / apparent_inertia_kg_m2) / (2.0 * M_PI);
}

double fastestElasticMode_rad_s(const Eigen::MatrixXd& M_link_kg_m2, const Eigen::VectorXd& stiffness_Nm_rad,
                                const Eigen::VectorXd& apparent_inertia_kg_m2) {
  const Eigen::Index n = stiffness_Nm_rad.size();
  if (M_link_kg_m2.rows() != n || M_link_kg_m2.cols() != n || apparent_inertia_kg_m2.size() != n) {
    throw std::invalid_argument("fastestElasticMode_rad_s: give an n x n mass matrix and n stiffnesses and inertias");
  }
  // State (q, theta): stiffness [K -K; -K K], mass diag(M, B).
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  for (Eigen::Index j = 0; j < n; ++j) {
    S(j, j) = S(n + j, n + j) = stiffness_Nm_rad[j];
    S(j, n + j) = S(n + j, j) = -stiffness_Nm_rad[j];
    T(n + j, n + j) = apparent_inertia_kg_m2[j];
  }
  T.topLeftCorner(n, n) = M_link_kg_m2;
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(S, T, Eigen::EigenvaluesOnly);
  if (solver.info() != Eigen::Success) {
    throw std::invalid_argument("fastestElasticMode_rad_s: the mass matrix is not symmetric positive definite");
  }
  return std::sqrt(std::max(0.0, solver.eigenvalues().maxCoeff()));
}

}  // namespace hwall::sim
