// The markerless camera calibration (hwall::tracking::calibrateCamera, docs/tracking.md,
// "Camera calibration") on the simulated rig: the demo's closed loop (sim.yaml's rig,
// controller.yaml, the shipped map) brings the board to the walls of
// launch_ros1/config/camera_calibration.yaml, as `hwall calibrate camera` has the controller
// do; at each the simulated Kinect (noise on) renders the DART world (rig, room) from its true
// pose: the default Kinect pose times a mounting error drawn at random (seeded), and the
// calibration starts from the default pose (what tf says). The arm's poses are simulated once;
// each draw renders and calibrates anew.
//
//   build/bench/bench_camera_calibration [--draws N (8)] [--seed S (13)] [--max-error-mm M (50)]
//                                       [--max-error-deg D (3)] [--rigid]
//
// Each draw: a translation of uniform direction and a length uniform in [M/5, M] mm, a
// rotation of uniform axis and an angle uniform in [D/5, D] deg (what a tape and a level
// leave), in the camera's optical frame.
// Figures: calibration_error_mm / _deg (max and mean over the draws: the result against the
// true pose), the baseline calibration_start_error_mm / _deg (the guess against it), the
// refusals, and the CPU time of one calibration (this thread; the machine may be shared).
#include <time.h>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <dart/dynamics/BodyNode.hpp>

#include "hwall/sim/depth_camera.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/testing/tracking_scene.hpp"
#include "hwall/tracking/camera_calibration.hpp"

namespace {

namespace hs = hwall::sim;
namespace tr = hwall::tracking;

constexpr double kPi = 3.14159265358979323846;

double threadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

}  // namespace

int main(int argc, char** argv) {
  int draws = 8;
  unsigned seed = 13;
  double max_mm = 50.0, max_deg = 3.0;
  bool rigid = false;
  for (int i = 1; i < argc; i += 2) {
    if (!std::strcmp(argv[i], "--rigid")) {
      rigid = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_camera_calibration: %s needs a value\n", argv[i]);
      return 2;
    }
    if (!std::strcmp(argv[i], "--draws")) draws = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--seed")) seed = static_cast<unsigned>(std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--max-error-mm")) max_mm = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-error-deg")) max_deg = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_camera_calibration: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const std::string poses_path = std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/camera_calibration.yaml";
  const YAML::Node file = YAML::LoadFile(poses_path);
  hs::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
  hwall::bench::printRig("bench_camera_calibration", config.rig);
  hs::ClosedLoop loop(config);
  const double settle_s = file["settle_s"].as<double>(), still = file["still_rad_s"].as<double>();
  const double timeout_s = file["move_timeout_s"].as<double>();
  std::vector<Eigen::VectorXd> qs;          // the joint states as reported (what the calibration gets)
  std::vector<Eigen::VectorXd> taus;        // ... and the measured joint torques
  std::vector<Eigen::VectorXd> positions;   // the skeleton's true positions then (what the camera sees)
  std::uint32_t id = 1;
  for (const YAML::Node& pose : file["poses"]) {
    hwall::control::HapticTarget target;
    target.kind = hwall::control::TargetKind::kStaticWall;
    target.target_id = id++;
    target.wall_yaw_rad = pose["yaw_deg"].as<double>() * kPi / 180.0;
    target.sample_index = -1;
    const std::vector<double> c = pose["contact_m"].as<std::vector<double>>();
    target.p_BaseContact_m = Eigen::Vector3d(c[0], c[1], c[2]);
    loop.streamTarget(target);
    const double start_s = loop.time_s();
    double still_since_s = -1.0;
    while (loop.time_s() - start_s < timeout_s) {
      loop.tick();
      const bool is_still = loop.state().qdot_rad_s.cwiseAbs().maxCoeff() < still;
      if (!is_still) still_since_s = -1.0;
      else if (still_since_s < 0.0) still_since_s = loop.time_s();
      if (still_since_s >= 0.0 && loop.time_s() - still_since_s >= settle_s && loop.time_s() - start_s > 0.5) break;
    }
    if (still_since_s < 0.0 || loop.time_s() - still_since_s < settle_s) {
      std::fprintf(stderr, "bench_camera_calibration: pose %u not reached (still) within %.0f s\n", id - 1, timeout_s);
      return 1;
    }
    qs.push_back(loop.state().q_rad);
    taus.push_back(loop.state().tau_measured_Nm);
    positions.push_back(loop.rig().skeleton()->getPositions());
    std::printf("# pose %u: q_deg", id - 1);
    for (int j = 0; j < qs.back().size(); ++j) std::printf(" %.1f", qs.back()[j] * 180.0 / kPi);
    std::printf(" (reached at %.2f s)\n", loop.time_s() - start_s);
  }
  dart::simulation::World& world = *const_cast<hs::RigWorld&>(loop.rig()).world();
  const Eigen::Isometry3d X_WorldBase = loop.rig().skeleton()->getBodyNode("iiwa_link_0")->getWorldTransform();
  const tr::RobotShapes shapes = tr::RobotShapes::fromUrdfFile(config.rig.urdf_path, hwall::testing::iiwaJointNames());
  const Eigen::Isometry3d X_BaseCameraNominal = X_WorldBase.inverse() * hs::defaultKinectPose();

  // As `hwall calibrate camera` does: the links at the controller's link-side estimate
  // q - tau_J / K (controller.yaml's joint stiffness; the rig reports motor-side positions).
  // --rigid: the positions as reported (what the calibration gives without it).
  tr::CalibrationParams params;
  if (!rigid) params.joint_stiffness_Nm_per_rad = config.controller.joint_stiffness_Nm_per_rad;
  std::printf("# joints posed at %s\n", rigid ? "the reported positions (--rigid)" : "q - tau_J / K (controller.yaml's K)");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.2, 1.0);
  std::vector<double> err_mm, err_deg, start_mm, start_deg, cpu_s;
  int refused = 0;
  for (int d = 0; d < draws; ++d) {
    Eigen::Isometry3d X_error = Eigen::Isometry3d::Identity();
    X_error.translation() = 1e-3 * max_mm * u(rng) * randomUnit(rng);
    X_error.linear() = Eigen::AngleAxisd(max_deg * u(rng) * kPi / 180.0, randomUnit(rng)).toRotationMatrix();
    const Eigen::Isometry3d X_BaseCameraTrue = X_BaseCameraNominal * X_error;
    hs::DepthCameraParams cp;
    cp.seed = seed * 1000 + static_cast<unsigned>(d);
    hs::DepthCamera camera(cp, X_WorldBase * X_BaseCameraTrue);
    std::vector<tr::CalibrationView> views;
    for (std::size_t k = 0; k < qs.size(); ++k) {
      loop.rig().skeleton()->setPositions(positions[k]);
      hs::DepthCloud cloud;
      camera.render(world, cloud);
      views.push_back({cloud.points, qs[k], taus[k]});
    }
    const double cpu0 = threadCpu_s();
    const tr::CalibrationOutput out = tr::calibrateCamera(shapes, views, X_BaseCameraNominal, params);
    cpu_s.push_back(threadCpu_s() - cpu0);
    start_mm.push_back(1e3 * tr::translationError_m(X_BaseCameraNominal, X_BaseCameraTrue));
    start_deg.push_back(tr::rotationError_deg(X_BaseCameraNominal, X_BaseCameraTrue));
    if (out.result != tr::CalibrationResult::kOk) {
      ++refused;
      std::printf("# draw %d: start %.1f mm %.2f deg: REFUSED %s: %s\n", d, start_mm.back(), start_deg.back(),
                  tr::toString(out.result), out.diagnostic.c_str());
      continue;
    }
    err_mm.push_back(1e3 * tr::translationError_m(out.X_BaseCamera, X_BaseCameraTrue));
    err_deg.push_back(tr::rotationError_deg(out.X_BaseCamera, X_BaseCameraTrue));
    std::printf("# draw %d: start %.1f mm %.2f deg -> %.2f mm %.3f deg (rms %.1f mm, %d iterations, pairs", d,
                start_mm.back(), start_deg.back(), err_mm.back(), err_deg.back(), 1e3 * out.rms_m, out.iterations);
    for (int n : out.points_per_view) std::printf(" %d", n);
    std::printf(")\n");
  }
  auto maxOf = [](const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); };
  auto meanOf = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / static_cast<double>(v.size());
  };
  std::sort(cpu_s.begin(), cpu_s.end());
  std::printf("calibration_draws: %d (seed %u, poses %zu)\n", draws, seed, qs.size());
  std::printf("calibration_refused: %d\n", refused);
  std::printf("calibration_start_error_mm: %.2f (mean %.2f)\n", maxOf(start_mm), meanOf(start_mm));
  std::printf("calibration_start_error_deg: %.3f (mean %.3f)\n", maxOf(start_deg), meanOf(start_deg));
  std::printf("calibration_error_mm: %.2f (mean %.2f)\n", maxOf(err_mm), meanOf(err_mm));
  std::printf("calibration_error_deg: %.3f (mean %.3f)\n", maxOf(err_deg), meanOf(err_deg));
  std::printf("calibration_cpu_s_median: %.2f\n", cpu_s.empty() ? NAN : cpu_s[cpu_s.size() / 2]);
  return refused == 0 ? 0 : 1;
}
