// Real-time factor of the whole simulated rig on one core: the arm's physics at 1 kHz
// (as bench_sim_physics), the scripted user reaching for and pushing the board
// (scenarios/reach_and_push_wall.yaml), and the Kinect-like camera rendering a 640 x 480
// frame at 30 Hz of sim time. The baseline, physics and user without the camera, is
// measured in the same run. The arm holds its home posture by gravity compensation.
//
//   build/bench/bench_sim_with_camera [seconds of sim time, default 6]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <dart/dynamics/Skeleton.hpp>

#include "hwall/sim/depth_camera.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace {

struct Run {
  double wall_s = 0.0;
  double sim_s = 0.0;
  double camera_wall_s = 0.0;
  int frames = 0;
  std::size_t valid_points = 0;  // of the last frame: the camera really saw the scene
};

Run simulate(double sim_seconds, bool with_camera) {
  const hwall::sim::RigWorldConfig config = hwall::bench::demoRigConfig();
  hwall::sim::RigWorld rig(config);
  hwall::sim::SimulatedUser user(hwall::sim::parseScenarioFile(
      std::string(HWALL_SOURCE_DIR) + "/scenarios/reach_and_push_wall.yaml"));
  user.addTo(*rig.world());
  hwall::sim::DepthCamera camera(hwall::sim::DepthCameraParams{}, hwall::sim::defaultKinectPose());
  hwall::sim::DepthCloud cloud;

  Run run;
  const int steps = static_cast<int>(std::lround(sim_seconds / config.time_step_s));
  const double frame_period_s = 1.0 / 30.0;
  double next_frame_s = 0.0;
  Eigen::VectorXd tau(7);
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < steps; ++k) {
    tau = rig.skeleton()->getGravityForces();
    rig.setJointTorqueCommand(tau);
    user.preStep(rig.time_s());
    rig.step();
    user.postStep(*rig.world());
    if (with_camera && rig.time_s() >= next_frame_s) {
      next_frame_s += frame_period_s;
      const auto frame_start = std::chrono::steady_clock::now();
      camera.render(*rig.world(), cloud);
      run.camera_wall_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - frame_start).count();
      ++run.frames;
    }
  }
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.sim_s = steps * config.time_step_s;
  if (with_camera) {
    for (const auto& p : cloud.points) run.valid_points += std::isfinite(p.z()) ? 1 : 0;
  }
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  const double sim_seconds = argc > 1 ? std::atof(argv[1]) : 6.0;
  if (!(sim_seconds > 0.0)) {
    std::fprintf(stderr, "usage: %s [sim seconds > 0]\n", argv[0]);
    return 2;
  }
  hwall::bench::printRig("bench_sim_with_camera", hwall::bench::demoRigConfig());
  const Run without = simulate(sim_seconds, false);
  const Run with = simulate(sim_seconds, true);
  if (with.frames == 0 || with.valid_points < 10000) {
    std::fprintf(stderr, "bench_sim_with_camera: the camera saw almost nothing (%zu points): scene broken\n",
                 with.valid_points);
    return 1;
  }
  std::printf("frames: %d, valid points in the last frame: %zu\n", with.frames, with.valid_points);
  std::printf("sim_rtf_physics_and_user: %.2f\n", without.sim_s / without.wall_s);
  std::printf("sim_rtf_with_camera: %.2f\n", with.sim_s / with.wall_s);
  std::printf("sim_camera_share_pct: %.1f\n", 100.0 * with.camera_wall_s / with.wall_s);
  return 0;
}
