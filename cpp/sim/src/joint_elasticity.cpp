#include "hwall/sim/joint_elasticity.hpp"

#include <cmath>

namespace hwall::sim {

double motorVelocityAfterStep(const MotorStep& m) {
  // B (v' - v) / dt = tau_d - K (theta + dt v' - q) - D (v' - qdot) - d v' - f_c
  const double a = m.inertia_kg_m2 + m.dt_s * m.dt_s * m.stiffness_Nm_rad +
                   m.dt_s * (m.damping_Nm_s_rad + m.viscous_Nm_s_rad);
  const double free = (m.inertia_kg_m2 * m.thetadot_rad_s +
                       m.dt_s * (m.tau_drive_Nm - m.stiffness_Nm_rad * (m.theta_rad - m.q_rad) +
                                 m.damping_Nm_s_rad * m.qdot_rad_s)) /
                      a;
  // Dry friction: it can stop the motor within the step (stick) or only slow it (slip).
  const double friction_dv = m.dt_s * m.coulomb_Nm / a;
  if (std::abs(free) <= friction_dv) return 0.0;
  return free - std::copysign(friction_dv, free);
}

double lockedLinkMotorFrequency_Hz(double stiffness_Nm_rad, double apparent_inertia_kg_m2) {
  return std::sqrt(stiffness_Nm_rad / apparent_inertia_kg_m2) / (2.0 * M_PI);
}

}  // namespace hwall::sim
