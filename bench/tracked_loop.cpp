// The haptic loop closed on the depth-camera tracker (issue 13, part 5): the controller's
// figures with the user's hand from hwall::tracking::Tracker beside the same with the hand
// from the simulator's truth, in the same run, on the same users.
//
// Quick users drawn at random (seeded) from the population of cpp/sim/include/hwall/sim/
// user_population.hpp reach for and push a static wall while the haptic controller brings the
// board (the closed loop of bench_quick_users, the demo's realistic rig; each user's board first
// waits at the previous user's wall). Each user runs twice on a fresh loop:
//   truth    the loop hands the controller DART's palm every tick (tracking:=truth);
//   tracked  the simulated Kinect (default pose, noise on) renders the world every 1/30 s of sim
//            time, the tracker (tracker.yaml's defaults) runs on the frame with the joint state of
//            that tick, and its output reaches the controller (setUserHand: palm, velocity, the
//            frame's stamp, confidence > 0 as tracked) once its latency has passed: the tracker's
//            CPU time for that frame (plus --transport_ms, the ROS hop of a real rig's cloud and
//            /hwall/user, 0 by default), rounded up to the 1 ms tick. Before that the controller
//            has the last frame's hand (and extrapolates it by its age, separation_monitor.hpp).
// Per user, from DART's truth at the palm's first touch of the board (the tick before, as
// bench_quick_users): the board's true speed toward the palm, board_arrived (in place first),
// and the board's face against the wall's contact point along the board's normal.
//
//   build/bench/bench_tracked_loop [--users N (default 10)] [--seeds S1,S2,... (default 13)]
//                                  [--transport_ms T (default 0)] [--set FIELD=VALUE]...
// --set changes a ControllerConfig field for both loops (an investigation, e.g. hand_first_brake=0)
// and says so; the figures that count are those of controller.yaml (no --set).
//
// Figures (every user of every seed counts; truth_ the baseline):
//   tracked_board_in_place_first_pct   board_arrived before the first touch, of all users (target >= 95)
//   tracked_contact_speed_p99_mps      p99 over the users who touched of max(0, v_toward) (target <= 0.05)
//   tracked_colocation_normal_mm       max over the users who touched of |n . (p_contact - p_panel)| (target <= 3);
//                                      _in_place_: over those with the board in place first
//   tracked_palm_contact_error_mm      the tracked palm the controller had at the first touch vs the true palm (max)
//   tracked_latency_ms                 cloud stamp to the hand's hand-over (p99; the tracker's CPU time + transport)
//   tracked_hand_first_brakes / _lost_hand_holds   users whose board braked for a hand coming first / held for a lost hand
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <dart/simulation/World.hpp>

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
using hwall::control::Mode;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kSettle_s = 2.5;  // as bench_quick_users: the board first waits at the previous user's wall
double g_transport_s = 0.0;

double threadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct UserResult {
  bool touched = false;
  double v_toward_mps = kNaN;
  bool in_place = false;
  double col_normal_mm = kNaN;
  double palm_error_mm = kNaN;  // tracked: the controller's hand vs the true palm at the touch
  bool safe_stop = false;
  bool hand_first = false;      // status.hand_first_brake at any tick after the target appeared
  bool lost_hold = false;       // status.hand_lost_hold at any tick after the target appeared
};

// A tracker output waiting for its latency to pass.
struct PendingHand {
  double due_s;
  hwall::control::UserHand hand;
};

UserResult runUser(const hs::QuickUser& u, const hs::QuickUser& previous, hs::ClosedLoopConfig config, bool tracked,
                   const hwall::model::RobotModel& model, std::shared_ptr<const hwall::map::ReachabilityLookup> map,
                   const tr::RobotShapes* shapes, std::uint64_t camera_seed, std::vector<double>& latency_ms) {
  config.hand_from_truth = !tracked;
  hs::QuickUserScript script = hs::quickUserScenario(u, kSettle_s);
  hs::ClosedLoop loop(config, model, std::move(map), std::move(script.scenario));
  loop.streamTarget(hs::wallTargetOf(previous));
  std::unique_ptr<hs::DepthCamera> camera;
  std::unique_ptr<tr::Tracker> tracker;
  hs::DepthCloud cloud;
  if (tracked) {
    hs::DepthCameraParams cp;
    cp.seed = camera_seed;
    camera = std::make_unique<hs::DepthCamera>(cp);
    tracker = std::make_unique<tr::Tracker>(tr::TrackerParams{}, *shapes);
  }
  const Eigen::Isometry3d X_BaseWorld = ht::X_WorldBase().inverse();
  const Eigen::Isometry3d X_BaseCamera = camera ? X_BaseWorld * camera->pose() : Eigen::Isometry3d::Identity();
  const double dt = config.controller.tick_s;
  std::deque<PendingHand> pending;
  hwall::control::UserHand given;  // what the controller has now (tracked run)
  UserResult r;
  bool sent = false;
  double next_frame_s = 0.0;
  hs::LoopTruth prev = loop.truth();
  bool prev_arrived = false;
  while (!loop.finished()) {
    if (!sent && loop.time_s() >= script.target_s - 1e-9) {
      loop.streamTarget(hs::wallTargetOf(u));
      sent = true;
    }
    loop.tick();
    const hs::LoopTruth& truth = loop.truth();
    const hwall::control::ControllerStatus& st = loop.status();
    r.safe_stop = r.safe_stop || st.mode == Mode::kSafeStop;
    if (sent) {
      r.hand_first = r.hand_first || st.hand_first_brake;
      r.lost_hold = r.lost_hold || st.hand_lost_hold;
    }
    if (!r.touched && truth.palm_on_board && truth.t_s >= script.reach_s) {
      r.touched = true;
      r.v_toward_mps = hs::boardSpeedTowardPalm(prev.X_BasePanel, prev.v_BasePanel_mps, truth.p_BasePalm_m);
      r.in_place = prev_arrived;
      const Eigen::Vector3d n = prev.X_BasePanel.linear().col(2);
      r.col_normal_mm = 1e3 * std::abs(n.dot(u.p_BaseContact_m - prev.X_BasePanel.translation()));
      if (tracked && given.tracked) r.palm_error_mm = 1e3 * (given.p_BaseHand_m - prev.p_BasePalm_m).norm();
    }
    prev = truth;
    prev_arrived = st.board_arrived;
    if (!tracked) continue;
    // The tracker's outputs whose latency has passed reach the controller before the next tick.
    while (!pending.empty() && pending.front().due_s <= loop.time_s() + 1e-9) {
      given = pending.front().hand;
      loop.controller().setUserHand(given);
      pending.pop_front();
    }
    if (loop.time_s() + 1e-9 < next_frame_s) continue;
    next_frame_s += 1.0 / 30.0;
    dart::simulation::World& world = *const_cast<hs::RigWorld&>(loop.rig()).world();
    camera->render(world, cloud);
    tr::TrackerInput in;
    in.cloud = ht::viewOf(cloud, loop.time_s());
    in.X_BaseCamera = X_BaseCamera;
    in.q_rad = loop.state().q_rad;
    in.joints_stamp_s = loop.time_s();
    in.publish_time_s = loop.time_s() + g_transport_s;  // the node predicts to its receipt of the cloud
    const double cpu0 = threadCpu_s();
    const tr::TrackerOutput& out = tracker->update(in);
    const double latency_s = threadCpu_s() - cpu0 + g_transport_s;
    latency_ms.push_back(1e3 * latency_s);
    PendingHand p;
    p.due_s = loop.time_s() + std::ceil(latency_s / dt - 1e-9) * dt;
    p.hand.t_s = out.stamp_s;
    p.hand.tracked = out.confidence > 0.0;
    p.hand.p_BaseHand_m = out.p_BasePalm_m;
    p.hand.v_BaseHand_mps = out.v_BasePalm_mps;
    pending.push_back(p);
  }
  return r;
}

struct Figures {
  std::vector<UserResult> users;
  double wall_s = 0.0;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1);
  return v[k];
}

void printFigures(const char* prefix, const Figures& f, bool tracked) {
  std::vector<double> speeds, cols, cols_in_place, palm_errors;
  int in_place = 0, safe_stops = 0, hand_first = 0, lost_holds = 0;
  for (const UserResult& r : f.users) {
    if (r.touched) {
      speeds.push_back(std::max(0.0, r.v_toward_mps));
      cols.push_back(r.col_normal_mm);
      if (r.in_place) cols_in_place.push_back(r.col_normal_mm);
      if (std::isfinite(r.palm_error_mm)) palm_errors.push_back(r.palm_error_mm);
    }
    in_place += r.in_place ? 1 : 0;
    safe_stops += r.safe_stop ? 1 : 0;
    hand_first += r.hand_first ? 1 : 0;
    lost_holds += r.lost_hold ? 1 : 0;
  }
  const int n = static_cast<int>(f.users.size());
  const int touched = static_cast<int>(speeds.size());
  std::printf("%sboard_in_place_first_pct: %.1f   (board_arrived before the palm's first touch, %d of %d users; target >= 95)\n",
              prefix, n > 0 ? 100.0 * in_place / n : kNaN, in_place, n);
  std::printf("%scontact_speed_p99_mps: %.4f   (p99 over the %d users who touched of the board's true speed toward the "
              "palm the tick before; max %.4f; target <= 0.05)\n",
              prefix, percentile(speeds, 0.99), touched, speeds.empty() ? kNaN : *std::max_element(speeds.begin(), speeds.end()));
  std::printf("%scolocation_normal_mm: %.2f   (max over those users of the board's face vs the wall's contact point along "
              "the board's normal; median %.2f; target <= 3)\n",
              prefix, cols.empty() ? kNaN : *std::max_element(cols.begin(), cols.end()), percentile(cols, 0.5));
  std::printf("%scolocation_normal_in_place_mm: %.2f   (the same over the %zu touches with the board in place first)\n", prefix,
              cols_in_place.empty() ? kNaN : *std::max_element(cols_in_place.begin(), cols_in_place.end()),
              cols_in_place.size());
  if (tracked)
    std::printf("%spalm_contact_error_mm: %.1f   (max over %zu touches of the tracked palm the controller had vs the true "
                "palm; median %.1f)\n",
                prefix, palm_errors.empty() ? kNaN : *std::max_element(palm_errors.begin(), palm_errors.end()),
                palm_errors.size(), percentile(palm_errors, 0.5));
  std::printf("%snever_touched: %d\n", prefix, n - touched);
  std::printf("%ssafe_stops: %d\n", prefix, safe_stops);
  std::printf("%shand_first_brakes: %d   (users whose board braked for a hand coming first)\n", prefix, hand_first);
  std::printf("%slost_hand_holds: %d   (users whose board held for a hand lost near it)\n", prefix, lost_holds);
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  hs::PopulationParams params;
  params.count = 10;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> overrides;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--users") == 0 && i + 1 < argc) {
      params.count = std::atoi(argv[++i]);
    } else if ((std::strcmp(argv[i], "--seeds") == 0 || std::strcmp(argv[i], "--seed") == 0) && i + 1 < argc) {
      for (const char* p = argv[++i]; *p;) {
        char* end = nullptr;
        seeds.push_back(std::strtoull(p, &end, 10));
        if (end == p) {
          std::fprintf(stderr, "bench_tracked_loop: --seeds wants numbers separated by commas (got '%s')\n", argv[i]);
          return 2;
        }
        p = *end == ',' ? end + 1 : end;
      }
    } else if (std::strcmp(argv[i], "--transport_ms") == 0 && i + 1 < argc) {
      g_transport_s = 1e-3 * std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
      overrides.push_back(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--users N (default 10)] [--seeds S1,S2,... (default 13)] [--transport_ms T (default 0)] "
                           "[--set FIELD=VALUE]...\n",
                   argv[0]);
      return 2;
    }
  }
  if (params.count < 1 || !(g_transport_s >= 0.0 && g_transport_s < 1.0)) {
    std::fprintf(stderr, "bench_tracked_loop: --users wants N >= 1, --transport_ms 0 to 1000\n");
    return 2;
  }
  if (seeds.empty()) seeds.push_back(13);
  try {
    hs::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
    hwall::bench::applyControllerOverrides(overrides, {&config.controller});
    hwall::bench::printRig("bench_tracked_loop", config.rig);
    const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
    auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
    const tr::RobotShapes shapes = tr::RobotShapes::fromUrdfFile(config.rig.urdf_path, model.jointNames());
    Figures truth_all, tracked_all;
    std::vector<double> latency_ms;
    for (const std::uint64_t seed : seeds) {
      params.seed = seed;
      const std::vector<hs::QuickUser> users = hs::drawQuickUsers(params, *map);
      std::printf("# seed %llu: %d quick users; per user: truth | tracked: v_toward mm/s, in place, col_n mm, palm err mm, "
                  "safe stop, hand-first brake, lost-hand hold\n",
                  static_cast<unsigned long long>(seed), params.count);
      for (std::size_t i = 0; i < users.size(); ++i) {
        const hs::QuickUser& previous = users[(i + users.size() - 1) % users.size()];
        auto begin = std::chrono::steady_clock::now();
        const UserResult a = runUser(users[i], previous, config, false, model, map, nullptr, 0, latency_ms);
        truth_all.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
        begin = std::chrono::steady_clock::now();
        const UserResult b = runUser(users[i], previous, config, true, model, map, &shapes, 1000 * seed + i, latency_ms);
        tracked_all.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
        truth_all.users.push_back(a);
        tracked_all.users.push_back(b);
        const auto cell = [](const UserResult& r) {
          char buf[120];
          std::snprintf(buf, sizeof buf, "%6.1f %s %6.2f %6.1f %s %s %s", 1e3 * r.v_toward_mps, r.in_place ? "y" : "n",
                        r.col_normal_mm, r.palm_error_mm, r.safe_stop ? "SS" : "--", r.hand_first ? "HF" : "--",
                        r.lost_hold ? "LH" : "--");
          return std::string(buf);
        };
        std::printf("# %3d height %.2f reach %.3f s lead %.3f s | %s | %s\n", users[i].id, users[i].height_m, users[i].reach_s,
                    users[i].lead_s, cell(a).c_str(), cell(b).c_str());
      }
    }
    std::string list;
    for (const std::uint64_t seed : seeds) list += (list.empty() ? "" : ",") + std::to_string(seed);
    std::printf("# over seed(s) %s, %d users each; the truth-fed baseline (truth_) and the tracker-fed loop (tracked_) on "
                "the same users\n",
                list.c_str(), params.count);
    printFigures("truth_", truth_all, false);
    printFigures("tracked_", tracked_all, true);
    std::printf("tracked_latency_ms: %.2f   (p99 over %zu frames of cloud stamp to the hand's hand-over: the tracker's CPU "
                "time, one core, + --transport_ms %.1f; no ROS serialisation; median %.2f; machine shared with other "
                "helpers' builds)\n",
                percentile(latency_ms, 0.99), latency_ms.size(), 1e3 * g_transport_s, percentile(latency_ms, 0.5));
    std::printf("# wall time: truth %.1f s, tracked %.1f s\n", truth_all.wall_s, tracked_all.wall_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_tracked_loop: %s\n", e.what());
    return 1;
  }
  return 0;
}
