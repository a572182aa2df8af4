// TEMPORARY SHIM (issue 11, branch i11-node): DELETE AT MERGE when the `rt` engineer's API is
// on main (HapticController::prepareTarget / applyTarget / noteUpdateWork, status().timing).
// It gives the node the names of that API on top of today's HapticController, so that the
// node's threading can be built and tested in parallel. At merge: delete this file and, in
// controller_node.cpp and tests/cpp/test_control_loop.cpp, replace
//   hwall::nodes::ShimController -> hwall::control::HapticController
//   hwall::nodes::PreparedTarget -> hwall::control::PreparedTarget
//   #include "controller_api_shim.hpp" -> (nothing; haptic_controller.hpp has them)
// What it does NOT do (the real API will): prepare off the control thread (here applyTarget
// runs today's setTarget, map lookups and door geometry included, on the control thread),
// and measure deadlines (noteUpdateWork is dropped).
#pragma once

#include <Eigen/Core>

#include "hwall/control/haptic_controller.hpp"

namespace hwall::nodes {

struct PreparedTarget {
  hwall::control::HapticTarget target;
};

class ShimController : public hwall::control::HapticController {
 public:
  using hwall::control::HapticController::HapticController;

  PreparedTarget prepareTarget(const hwall::control::HapticTarget& target) const { return PreparedTarget{target}; }
  void applyTarget(const PreparedTarget& prepared, double t_s) noexcept {
    try {
      setTarget(prepared.target, t_s);
    } catch (...) {
      // Today's setTarget is not noexcept; the real applyTarget is. The target is dropped.
    }
  }
  void noteUpdateWork(double /*work_s*/) noexcept {}
  const Eigen::VectorXd& update(const hwall::control::RobotState& state) noexcept {
    return hwall::control::HapticController::update(state);
  }
};

}  // namespace hwall::nodes
