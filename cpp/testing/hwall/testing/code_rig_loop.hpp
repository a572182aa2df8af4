// The closed loop of the controller's logic tests: the shipped URDF and map on a rig built in
// code (every realism part off: RigWorldConfig's defaults), at the authors' home pose. Tests of
// logic use it so that their outcome does not hang on the physics of the realistic rig
// (launch_ros1/config/sim.yaml), which the benchmarks and the fault cases run.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <string>

#include "hwall/sim/closed_loop.hpp"

namespace hwall::testing {

inline hwall::sim::ClosedLoopConfig codeRigLoopConfig() {
  hwall::sim::ClosedLoopConfig config;
  config.rig.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  config.rig.q0_rad = Eigen::VectorXd(7);
  config.rig.q0_rad << 0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0;  // deg: the authors' home pose
  config.rig.q0_rad *= M_PI / 180.0;
  config.map_path = std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap";
  return config;
}

}  // namespace hwall::testing
