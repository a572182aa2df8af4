// The depth-camera tracker (hwall::tracking::Tracker, docs/tracking.md) on the simulated rig:
// quick users drawn at random (seeded) from the population of cpp/sim/include/hwall/sim/
// user_population.hpp reach for and push a static wall while the haptic controller brings
// the board there (the closed loop of bench_quick_users, on the demo's realistic rig); the
// simulated Kinect (default pose, noise on) renders the DART world at 30 Hz of sim time and
// the tracker runs on every frame with the measured joint state. The truth (the simulated
// user's) is the reference: its own errors are zero by construction, so the truth-fed
// baseline printed beside is the per-frame measurement before the Kalman filter
// (unfiltered_*) and the truth's palm held for one camera period (a perfect 30 Hz tracker
// without prediction: held_truth_*).
//
//   build/bench/bench_tracker [--users N (default 10)] [--seed S (default 13)]
//
// Figures, over the frames where the hand is out (the user's reach, push, hold and release
// with the true palm >= 0.3 m ahead of the head, horizontally):
//   tracker_ms_per_frame_p99 / _median   CPU time of Tracker::update (this thread, one core,
//                                        640 x 480), over all frames
//   tracker_stage_ms_<stage>             each stage's CPU time (TrackerOutput::times), p99 and
//                                        median over all frames
//   palm_rms_mm, head_rms_mm             published (filtered) vs true, frames with confidence > 0
//   palm_velocity_rms_mps                published palm velocity vs the true one
//   palm_contact_error_mm                max over users of the published palm's error at the
//                                        first frame with the palm touching the board
//   tracking_loss_pct                    frames with the palm in view (>= 20 valid pixels of
//                                        it) but confidence 0
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/ShapeNode.hpp>

#include "hwall/map/map_file.hpp"
#include "hwall/sim/depth_camera.hpp"
#include "hwall/sim/user_population.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/testing/tracking_scene.hpp"
#include "hwall/tracking/tracker.hpp"

namespace {

namespace hs = hwall::sim;
namespace tr = hwall::tracking;
namespace ht = hwall::testing;

constexpr double kSettle_s = 2.5;
tr::TrackerParams g_params;  // the defaults (tracker.yaml); --voxel_m / --cluster_tolerance_m to explore  // as bench_quick_users: the board first waits at the previous user's wall

double threadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Figures {
  std::vector<double> cpu_ms;
  std::map<std::string, std::vector<double>> stage_ms;  // per stage, every frame
  double palm_sq = 0, head_sq = 0, vel_sq = 0, raw_palm_sq = 0, raw_head_sq = 0, held_sq = 0;
  long tracked = 0, raw = 0, window = 0, in_view = 0, lost_in_view = 0, frames = 0, held = 0;
  double contact_max_mm = 0.0;
  int contacts = 0, users = 0;
  std::map<std::string, long> results;  // in the window
};

// The primitive id the camera gives the active palm (render(world) numbers the visible shapes
// in collectRayPrimitives' order), found by the palm box's pose.
int palmPrimitiveId(const dart::simulation::World& world, const hs::DepthCamera& camera, const hs::SimulatedUser& user) {
  const Eigen::Isometry3d X = user.palmBody()->getShapeNode(0)->getWorldTransform();
  for (const hs::RayPrimitive& p : hs::collectRayPrimitives(world, camera.params().invisible_names))
    if ((p.X_WorldShape.translation() - X.translation()).norm() < 1e-9) return p.id;
  return -1;
}

void runUser(const hs::QuickUser& u, const hs::QuickUser& previous, const hs::ClosedLoopConfig& config,
             const hwall::model::RobotModel& model, std::shared_ptr<const hwall::map::ReachabilityLookup> map,
             const tr::RobotShapes& shapes, std::uint64_t seed, Figures& f) {
  hs::QuickUserScript script = hs::quickUserScenario(u, kSettle_s);
  hs::ClosedLoop loop(config, model, std::move(map), std::move(script.scenario));
  loop.streamTarget(hwall::sim::wallTargetOf(previous));
  hs::DepthCameraParams cp;
  cp.seed = seed;
  hs::DepthCamera camera(cp);
  hs::DepthCloud cloud;
  tr::Tracker tracker(g_params, shapes);
  const Eigen::Isometry3d X_BaseWorld = ht::X_WorldBase().inverse();
  const Eigen::Isometry3d X_BaseCamera = X_BaseWorld * camera.pose();
  bool sent = false, touched = false;
  double next_frame_s = 0.0;
  Eigen::Vector3d held_truth = Eigen::Vector3d::Zero();
  bool have_held = false;
  ++f.users;
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= script.target_s - 1e-9) {
      loop.streamTarget(hwall::sim::wallTargetOf(u));
      sent = true;
    }
    loop.tick();
    if (loop.time_s() + 1e-9 < next_frame_s) continue;
    next_frame_s += 1.0 / 30.0;
    dart::simulation::World& world = *const_cast<hs::RigWorld&>(loop.rig()).world();
    camera.render(world, cloud);
    tr::TrackerInput in;
    in.cloud = ht::viewOf(cloud, loop.time_s());
    in.X_BaseCamera = X_BaseCamera;
    in.q_rad = loop.state().q_rad;
    in.joints_stamp_s = loop.time_s();  // the state of this tick
    in.publish_time_s = loop.time_s();
    const double cpu0 = threadCpu_s();
    const tr::TrackerOutput& out = tracker.update(in);
    f.cpu_ms.push_back(1e3 * (threadCpu_s() - cpu0));
    ++f.frames;
    const tr::StageTimes& st = out.times;
    for (const auto& [name, ms] : {std::pair<const char*, double>{"check", st.check_ms}, {"voxels", st.voxels_ms},
                                   {"self_filter", st.self_filter_ms}, {"cluster", st.cluster_ms}, {"user", st.user_ms},
                                   {"hand", st.hand_ms}, {"head", st.head_ms}, {"kalman", st.kalman_ms}})
      f.stage_ms[name].push_back(ms);

    const hs::UserTruth& truth = loop.user().truth();
    const Eigen::Vector3d palm = X_BaseWorld * truth.X_WorldPalm.translation();
    const Eigen::Vector3d head = X_BaseWorld * truth.X_WorldHead.translation();
    const Eigen::Vector3d v_palm = X_BaseWorld.linear() * truth.v_WorldPalm;
    using Kind = hs::UserAction::Kind;
    const bool acting = truth.action == Kind::Reach || truth.action == Kind::Push || truth.action == Kind::Hold ||
                        truth.action == Kind::Release;
    const bool out_reaching = acting && (palm - head).head<2>().norm() >= 0.3;
    const bool first_touch = !touched && sent && truth.in_contact && truth.t_s >= script.reach_s;
    if (first_touch) {
      touched = true;
      ++f.contacts;
      f.contact_max_mm = std::max(f.contact_max_mm, 1e3 * (out.p_BasePalm_m - palm).norm());
    }
    int palm_pixels = 0;
    if (out_reaching || first_touch) {
      const int id = palmPrimitiveId(world, camera, loop.user());
      for (std::size_t i = 0; i < cloud.points.size(); ++i)
        palm_pixels += camera.hitId()[i] == id && std::isfinite(cloud.points[i].z()) ? 1 : 0;
    }
    if (std::getenv("HWALL_TRACKER_TRACE") && (out_reaching || first_touch)) {
      // The true and the measured palm in the panel's frame (z: out of the board's user face).
      const Eigen::Isometry3d X_PanelBase = shapes.linkPose(in.q_rad, "panel").inverse();
      const Eigen::Vector3d p_PanelPalm = X_PanelBase * palm, p_PanelMeasured = X_PanelBase * out.p_BasePalmMeasured_m;
      if (std::string(std::getenv("HWALL_TRACKER_TRACE")) == "2") {
        // The palm's visible pixels in the panel's frame: mean and extent.
        const int id = palmPrimitiveId(world, camera, loop.user());
        Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo, mean = Eigen::Vector3d::Zero();
        int k = 0;
        for (std::size_t i = 0; i < cloud.points.size(); ++i) {
          if (camera.hitId()[i] != id || !std::isfinite(cloud.points[i].z())) continue;
          const Eigen::Vector3d q = X_PanelBase * (X_BaseCamera * cloud.points[i].cast<double>());
          lo = lo.cwiseMin(q);
          hi = hi.cwiseMax(q);
          mean += q;
          ++k;
        }
        if (k > 0)
          std::printf("# palm_px_panel mean (%.0f %.0f %.0f) lo (%.0f %.0f %.0f) hi (%.0f %.0f %.0f) mm\n", 1e3 * mean.x() / k,
                      1e3 * mean.y() / k, 1e3 * mean.z() / k, 1e3 * lo.x(), 1e3 * lo.y(), 1e3 * lo.z(), 1e3 * hi.x(),
                      1e3 * hi.y(), 1e3 * hi.z());
      }
      std::printf("# trace u %d t %.3f %s%s conf %.2f hidden %.2f err %.0f mm cpu %.1f ms | palm_px %d palm@panel (%.0f %.0f %.0f) "
                  "meas@panel (%.0f %.0f %.0f) mm | valid %zu crop %zu floor %zu vox %zu robot %zu clusters %zu user %zu "
                  "hand %zu | %s\n",
                  f.users, truth.t_s, tr::toString(out.result), first_touch ? " FIRST_TOUCH" : "", out.confidence,
                  out.palm_hidden_fraction, 1e3 * (out.p_BasePalm_m - palm).norm(), f.cpu_ms.back(), palm_pixels, 1e3 * p_PanelPalm.x(),
                  1e3 * p_PanelPalm.y(), 1e3 * p_PanelPalm.z(), 1e3 * p_PanelMeasured.x(), 1e3 * p_PanelMeasured.y(),
                  1e3 * p_PanelMeasured.z(), out.counts.valid, out.counts.cropped, out.counts.after_floor,
                  out.counts.voxels, out.counts.after_self_filter, out.counts.clusters, out.counts.user, out.counts.hand,
                  out.diagnostic.c_str());
    }
    if (out_reaching) {
      ++f.window;
      ++f.results[tr::toString(out.result)];
      if (palm_pixels >= 20) {
        ++f.in_view;
        f.lost_in_view += out.confidence > 0.0 ? 0 : 1;
      }
      if (out.confidence > 0.0) {
        ++f.tracked;
        f.palm_sq += (out.p_BasePalm_m - palm).squaredNorm();
        f.head_sq += (out.p_BaseHead_m - head).squaredNorm();
        f.vel_sq += (out.v_BasePalm_mps - v_palm).squaredNorm();
      }
      if (out.result == tr::TrackResult::kTracked || out.result == tr::TrackResult::kOutlier) {
        ++f.raw;
        f.raw_palm_sq += (out.p_BasePalmMeasured_m - palm).squaredNorm();
        f.raw_head_sq += (out.p_BaseHeadMeasured_m - head).squaredNorm();
      }
      if (have_held) {
        ++f.held;
        f.held_sq += (held_truth - palm).squaredNorm();
      }
    }
    held_truth = palm;
    have_held = true;
  }
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1);
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines as they come (the run takes minutes)
  hs::PopulationParams params;
  params.count = 10;
  params.seed = 13;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--users") == 0 && i + 1 < argc) {
      params.count = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      params.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--voxel_m") == 0 && i + 1 < argc) {
      g_params.voxel_m = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--cluster_tolerance_m") == 0 && i + 1 < argc) {
      g_params.cluster_tolerance_m = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--users N (default 10)] [--seed S (default 13)] [--voxel_m V] [--cluster_tolerance_m C]\n", argv[0]);
      return 2;
    }
  }
  if (params.count < 1) {
    std::fprintf(stderr, "bench_tracker: --users wants N >= 1\n");
    return 2;
  }
  try {
    const hs::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
    hwall::bench::printRig("bench_tracker", config.rig);
    const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
    auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
    const std::vector<hs::QuickUser> users = hs::drawQuickUsers(params, *map);
    const tr::RobotShapes shapes = tr::RobotShapes::fromUrdfFile(config.rig.urdf_path, model.jointNames());
    std::printf("# %d quick users (seed %llu), the Kinect at its default pose, tracker defaults "
                "(launch_ros1/config/tracker.yaml)\n",
                params.count, static_cast<unsigned long long>(params.seed));
    Figures f;
    const auto begin = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < users.size(); ++i)
      runUser(users[i], users[(i + users.size() - 1) % users.size()], config, model, map, shapes, 1000 + i, f);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    const auto rms = [](double sq, long n) { return n > 0 ? std::sqrt(sq / static_cast<double>(n)) : NAN; };
    std::printf("tracker_ms_per_frame_p99: %.2f   (CPU time of one update, one core, 640 x 480, %ld frames; machine shared "
                "with other builds: CPU time, not wall; target <= 5)\n",
                percentile(f.cpu_ms, 0.99), f.frames);
    std::printf("tracker_ms_per_frame_median: %.2f\n", percentile(f.cpu_ms, 0.5));
    for (const char* name : {"check", "voxels", "self_filter", "cluster", "user", "hand", "head", "kalman"})
      std::printf("tracker_stage_ms_%s: %.2f   (p99; median %.2f)\n", name, percentile(f.stage_ms[name], 0.99),
                  percentile(f.stage_ms[name], 0.5));
    std::printf("palm_rms_mm: %.1f   (published vs true, %ld of %ld hand-out frames with confidence > 0; target <= 10)\n",
                1e3 * rms(f.palm_sq, f.tracked), f.tracked, f.window);
    std::printf("palm_contact_error_mm: %.1f   (max over the %d users whose palm touched the board, at the first "
                "frame of the touch; target <= 10)\n",
                f.contact_max_mm, f.contacts);
    std::printf("head_rms_mm: %.1f   (target <= 20)\n", 1e3 * rms(f.head_sq, f.tracked));
    std::printf("palm_velocity_rms_mps: %.3f\n", rms(f.vel_sq, f.tracked));
    std::printf("tracking_loss_pct: %.2f   (%ld of %ld frames with the palm in view had confidence 0; target <= 1)\n",
                f.in_view > 0 ? 100.0 * static_cast<double>(f.lost_in_view) / static_cast<double>(f.in_view) : NAN,
                f.lost_in_view, f.in_view);
    std::printf("baseline_unfiltered_palm_rms_mm: %.1f   (the frame's measurement before the Kalman filter, %ld frames)\n",
                1e3 * rms(f.raw_palm_sq, f.raw), f.raw);
    std::printf("baseline_unfiltered_head_rms_mm: %.1f\n", 1e3 * rms(f.raw_head_sq, f.raw));
    std::printf("baseline_held_truth_palm_rms_mm: %.1f   (the truth sampled at 30 Hz and held one frame: a perfect "
                "tracker without prediction)\n",
                1e3 * rms(f.held_sq, f.held));
    std::printf("# results in the hand-out frames:");
    for (const auto& [name, count] : f.results) std::printf(" %s %ld", name.c_str(), count);
    std::printf("\n# %d users in %.1f s wall\n", f.users, wall_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_tracker: %s\n", e.what());
    return 1;
  }
  return 0;
}
