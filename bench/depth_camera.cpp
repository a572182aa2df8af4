// Milliseconds per simulated Kinect frame (640 x 480, noise and dropouts on) in the
// simulator's own scene: RigWorld (arm in the authors' home pose held by gravity
// compensation, cart, tool, board, floor and the four walls of the room), the user
// reaching for the board, seen from the default Kinect pose. Each frame includes collecting
// the world's shapes. One thread. camera_ms_per_frame is the CPU time of the rendering thread
// (median of 15 batches of 20 frames), so other processes on the machine do not inflate it;
// camera_wall_ms_per_frame is the wall-clock time.
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/simulation/World.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/sim/depth_camera.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

int main() {
  hwall::bench::printRig("bench_depth_camera", hwall::bench::demoRigConfig());
  hwall::sim::RigWorld rig(hwall::bench::demoRigConfig());
  dart::simulation::World& world = *rig.world();

  const Eigen::Vector3d p_board = rig.skeleton()->getBodyNode("panel")->getWorldTransform().translation();
  char yaml[512];
  std::snprintf(yaml, sizeof yaml,
                "start: {x_m: %.3f, y_m: %.3f, yaw_deg: 180}\nactions:\n  - stand: {duration_s: 0.2}\n"
                "  - reach: {to: [%.3f, %.3f, %.3f], palm_normal: [-1, 0, 0], duration_s: 0.7}\n"
                "  - hold: {duration_s: 1.0}\n",
                p_board.x() + 0.55, p_board.y() - 0.15, p_board.x() + 0.02, p_board.y(), p_board.z());
  hwall::sim::SimulatedUser user(hwall::sim::parseScenarioString(yaml, "bench"));
  user.addTo(world);
  while (rig.time_s() < 0.6) {  // mid-reach: the arm of the user stretched out
    rig.setJointTorqueCommand(rig.skeleton()->getGravityForces());
    user.preStep(rig.time_s());
    rig.step();
    user.postStep(world);
  }

  hwall::sim::DepthCamera camera;
  hwall::sim::DepthCloud cloud;
  for (int i = 0; i < 5; ++i) camera.render(world, cloud);  // warm-up: buffers allocated
  // CPU time of this thread (what a frame costs on one core, whatever else the machine runs)
  // and wall-clock time.
  auto cpu_ms = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
  };
  // The machine may be shared: time 15 batches of 20 frames and report the median batch.
  const int batches = 15, frames = 20;
  std::vector<double> cpu, wall;
  for (int b = 0; b < batches; ++b) {
    const double c0 = cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < frames; ++i) camera.render(world, cloud);
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back((cpu_ms() - c0) / frames);
    wall.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count() / frames);
  }
  std::sort(cpu.begin(), cpu.end());
  std::sort(wall.begin(), wall.end());
  std::printf("camera_ms_per_frame: %.3f\n", cpu[batches / 2]);
  std::printf("camera_wall_ms_per_frame: %.3f\n", wall[batches / 2]);
  return cloud.num_valid > 0 ? 0 : 1;
}
