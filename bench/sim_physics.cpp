// Real-time factor of the rig's physics alone (RigWorld::step at 1 kHz: DART forward
// dynamics, collision detection with self-collision on, constraints, torque sensors) on one
// core: simulated seconds per wall-clock second. The arm is driven by gravity compensation
// plus a sinusoid so that it moves through its workspace rather than resting.
//
//   build/bench/bench_sim_physics [seconds of sim time, default 20]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <dart/dynamics/Skeleton.hpp>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/sim/rig_world.hpp"

int main(int argc, char** argv) {
  const double sim_seconds = argc > 1 ? std::atof(argv[1]) : 20.0;
  if (!(sim_seconds > 0.0)) {
    std::fprintf(stderr, "usage: %s [sim seconds > 0]\n", argv[0]);
    return 2;
  }
  const hwall::sim::RigWorldConfig config = hwall::bench::demoRigConfig();
  hwall::bench::printRig("bench_sim_physics", config);
  hwall::sim::RigWorld rig(config);

  const int steps = static_cast<int>(std::lround(sim_seconds / config.time_step_s));
  Eigen::VectorXd tau(7);
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < steps; ++k) {
    // Gravity compensation from DART's own model (part of the cost a controller would add
    // elsewhere; kept here so the arm stays in its workspace for the whole run).
    tau = rig.skeleton()->getGravityForces();
    const double t = rig.time_s();
    for (int j = 0; j < 7; ++j) tau[j] += 5.0 * std::sin(2.0 * M_PI * 0.5 * (1.0 + 0.2 * j) * t);
    rig.setJointTorqueCommand(tau);
    rig.step();
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("sim_step_us: %.2f\n", 1e6 * wall_s / steps);
  std::printf("sim_rtf_physics: %.2f\n", (steps * config.time_step_s) / wall_s);
  return 0;
}
