// The rig the simulator benchmarks run: the authors' home posture, some joint damping and
// friction and torque-sensor noise, so that the figures include that work.
#pragma once

#include <cmath>
#include <string>

#include "hwall/sim/rig_world.hpp"

namespace hwall::bench {

inline hwall::sim::RigWorldConfig benchmarkRigConfig() {
  hwall::sim::RigWorldConfig config;
  config.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  config.time_step_s = 1e-3;
  config.q0_rad = Eigen::VectorXd(7);
  config.q0_rad << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;
  config.q0_rad *= M_PI / 180.0;
  config.joint_damping_Nm_s_rad = Eigen::VectorXd::Constant(7, 0.5);
  config.joint_coulomb_friction_Nm = Eigen::VectorXd::Constant(7, 0.2);
  config.torque_sensor.noise_sigma_Nm = 0.05;
  return config;
}

}  // namespace hwall::bench
