// Soak (issue 11, deliverable 4): one long simulated session on the realistic rig
// (launch_ros1/config/sim.yaml) of random (seeded) touches and doors, as fast as the machine
// goes, with a deadline monitor on every tick. The user walks to each wall, turns, looks,
// reaches (0.5 to 0.8 s), pushes (10 to 40 N), releases and lowers the hand; every fourth
// episode is a revolving door that the user swings open 15 to 30 deg. The touch points are
// the quick-user population's (hwall::sim::drawQuickUsers: heights, places, wall yaws between
// the map's samples, hip-height walls). The VR side streams each episode's target from the
// start of its walk.
//
// Deadline monitor: the controller's own (status().timing, fed by ClosedLoop with update()'s
// measured wall time through noteUpdateWork): soak_missed_deadlines is its deadline_misses
// (work above controller.yaml's update_work_budget_s) and soak_late_periods its late periods
// (state stamps more than late_period_s apart). Also counted by the bench itself: ticks whose
// update() wall time or thread CPU time exceeds --budget-us (default 1000: the whole 1 kHz
// period), CPU time over 200 us (tick_cpu_max's target), and state stamps whose period differs
// from the rig's step by more than 1 us. A SAFE_STOP is unplanned (no fault is injected); the operator
// resets it once the arm rests so that the session goes on, and it is counted.
// Memory: VmRSS at the start (after the loop is built), after 10 % of the session and at the
// end. The loop keeps no per-tick record (ClosedLoopConfig::keep_update_times = false).
//
//   build/bench/bench_soak [--duration-s S (default 3600)] [--seed N] [--budget-us US]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bench_rig.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/user_population.hpp"

namespace {

using hwall::control::HapticTarget;
using hwall::control::Mode;
constexpr double kDeg = M_PI / 180.0;
constexpr double kBaseHeight_m = 0.84;
constexpr double kStandOff_m = 0.45;

long vmRss_kB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

std::string v3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s.precision(9);
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

struct Episode {
  HapticTarget target;
  double start_s = 0.0;  // walk start: the target is streamed from here
};

// The session: episodes until duration_s. Returns the scenario YAML and the episodes.
std::string sessionYaml(const std::vector<hwall::sim::QuickUser>& users, double duration_s, std::uint64_t seed,
                        std::vector<Episode>& episodes, std::vector<int>& walk_index) {
  std::mt19937_64 rng(seed);
  const auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  std::ostringstream y;
  y.precision(9);
  y << "name: bench_soak\nstart: {x_m: 1.5, y_m: 0.0, yaw_deg: 180}\nactions:\n  - stand: {duration_s: 1.0}\n";
  int index = 1;
  double t = 1.0;  // the timeline's estimate only decides when to stop adding episodes
  std::size_t k = 0;
  while (t < duration_s) {
    Episode e;
    e.target.target_id = static_cast<std::uint32_t>(episodes.size() + 1);
    const bool door = episodes.size() % 4 == 3;
    if (door) {
      // The benchmark's door (bench/haptic_controller.cpp): closed at yaw 0, hinge 0.4 m left.
      const Eigen::Vector3d c(0.90, 0.15, 0.40), hinge(0.90, -0.25, 0.40), n(1.0, 0.0, 0.0);
      e.target.kind = hwall::control::TargetKind::kDoor;
      e.target.wall_yaw_rad = 0.0;
      e.target.p_BaseContact_m = c;
      e.target.p_BaseHinge_m = hinge;
      e.target.door_width_m = 0.8;
      e.target.door_stiffness_N_per_m = 150.0;
      e.target.door_damping_Ns_per_m = 5.0;
      const Eigen::Vector3d p = c + Eigen::Vector3d(0, 0, kBaseHeight_m);
      const Eigen::Vector3d spot = p + kStandOff_m * n;
      const double sweep_deg = uniform(15.0, 30.0);
      walk_index.push_back(index);
      y << "  - walk: {to: [" << spot.x() << ", " << spot.y() << "], speed_mps: 1.0}\n";
      y << "  - turn: {yaw_deg: 180, duration_s: 0.3}\n";
      y << "  - look: {at: " << v3(p) << ", duration_s: 0.3}\n";
      y << "  - reach: {to: " << v3(p) << ", palm_normal: " << v3(-n) << ", duration_s: 0.7}\n";
      y << "  - push_door: {hinge: [" << hinge.x() << ", " << hinge.y() << "], sweep_deg: " << sweep_deg
        << ", force_N: 8, duration_s: 2.5}\n";
      y << "  - release: {distance_m: 0.12, duration_s: 0.5}\n";
      y << "  - lower: {duration_s: 0.5}\n";
      index += 7;
      t += 1.5 + 0.3 + 0.3 + 0.7 + 2.5 + 0.5 + 0.5;
    } else {
      const hwall::sim::QuickUser& u = users[k++ % users.size()];
      const Eigen::Vector3d n(std::cos(u.wall_yaw_rad), std::sin(u.wall_yaw_rad), 0.0);
      e.target.kind = hwall::control::TargetKind::kStaticWall;
      e.target.wall_yaw_rad = u.wall_yaw_rad;
      e.target.sample_index = -1;
      e.target.p_BaseContact_m = u.p_BaseContact_m;
      const Eigen::Vector3d p = u.p_BaseContact_m + Eigen::Vector3d(0, 0, kBaseHeight_m);
      const Eigen::Vector3d spot = p + kStandOff_m * n;
      walk_index.push_back(index);
      y << "  - walk: {to: [" << spot.x() << ", " << spot.y() << "], speed_mps: 1.0}\n";
      y << "  - turn: {yaw_deg: " << u.wall_yaw_rad / kDeg + 180.0 << ", duration_s: 0.3}\n";
      y << "  - look: {at: " << v3(p) << ", duration_s: 0.3}\n";
      y << "  - reach: {to: " << v3(p) << ", palm_normal: " << v3(-n) << ", duration_s: " << u.reach_s << "}\n";
      y << "  - push: {force_N: [[0.0, 0.0], [0.5, " << u.push_N << "], [1.0, " << u.push_N << "]], direction: " << v3(-n)
        << ", max_travel_m: 0.05}\n";
      y << "  - release: {distance_m: 0.12, duration_s: 0.3}\n";
      y << "  - lower: {duration_s: 0.5}\n";
      index += 7;
      t += 1.5 + 0.3 + 0.3 + u.reach_s + 1.0 + 0.3 + 0.5;
    }
    episodes.push_back(e);
  }
  y << "  - stand: {duration_s: 1.0}\n";
  return y.str();
}

}  // namespace

int main(int argc, char** argv) {
  double duration_s = 3600.0;
  std::uint64_t seed = 4;
  double budget_us = 1000.0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--duration-s") == 0 && i + 1 < argc) {
      duration_s = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--budget-us") == 0 && i + 1 < argc) {
      budget_us = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--duration-s S > 10 (default 3600)] [--seed N] [--budget-us US > 0 (default 1000)]\n",
                   argv[0]);
      return 2;
    }
  }
  if (!(duration_s > 10.0) || !(budget_us > 0.0)) {
    std::fprintf(stderr, "bench_soak: --duration-s must be > 10 s and --budget-us > 0\n");
    return 2;
  }
  try {
    hwall::sim::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
    config.keep_update_times = false;
    hwall::bench::printRig("soak", config.rig);
    hwall::sim::PopulationParams params;
    params.seed = seed;
    params.count = 50;
    std::vector<hwall::sim::QuickUser> users;
    {
      const hwall::map::ReachabilityLookup map(hwall::map::readMapFile(config.map_path));
      users = hwall::sim::drawQuickUsers(params, map);
    }
    std::vector<Episode> episodes;
    std::vector<int> walk_index;
    hwall::sim::Scenario scenario;
    // The episodes' walks take what their distances say: add episodes until the parsed
    // timeline is at least duration_s long.
    for (double planned_s = duration_s;;) {
      episodes.clear();
      walk_index.clear();
      scenario = hwall::sim::parseScenarioString(sessionYaml(users, planned_s, seed, episodes, walk_index),
                                                 "bench_soak session");
      if (scenario.duration_s() >= duration_s) break;
      planned_s += duration_s - scenario.duration_s() + 5.0;
    }
    for (std::size_t i = 0; i < episodes.size(); ++i)
      episodes[i].start_s = scenario.actions[static_cast<std::size_t>(walk_index[i])].start_s;
    const double session_s = scenario.duration_s();
    std::printf("# soak: %zu episodes (every 4th a door), %.1f s of sim time, seed %llu, deadline budget %.0f us\n",
                episodes.size(), session_s, static_cast<unsigned long long>(seed), budget_us);
    const auto wall_begin = std::chrono::steady_clock::now();
    hwall::sim::ClosedLoop loop(config, std::move(scenario));
    loop.streamTarget(HapticTarget{});
    const long rss_start_kB = vmRss_kB();
    long rss_10pct_kB = -1;
    std::size_t current = 0;
    bool sent = false;
    long ticks = 0, missed_wall = 0, missed_cpu = 0, over_200us_cpu = 0, bad_periods = 0;
    long safe_stops = 0, resets = 0, arm_moves = 0, onsets = 0;
    double max_wall_us = 0.0, max_cpu_us = 0.0, still_since_s = std::numeric_limits<double>::quiet_NaN();
    double last_state_s = loop.state().t_s, last_onset_s = loop.status().contact_time_s;
    Mode last_mode = loop.status().mode;
    const double dt = config.rig.time_step_s;
    while (!loop.finished()) {
      while (current + 1 < episodes.size() && loop.time_s() >= episodes[current + 1].start_s - 1e-9) {
        ++current;
        sent = false;
      }
      if (!sent && loop.time_s() >= episodes[current].start_s - 1e-9) {
        loop.streamTarget(episodes[current].target);
        sent = true;
      }
      loop.tick();
      ++ticks;
      const double w = loop.lastUpdate_us(), c = loop.lastUpdateCpu_us();
      max_wall_us = std::max(max_wall_us, w);
      max_cpu_us = std::max(max_cpu_us, c);
      if (w > budget_us) ++missed_wall;
      if (c > budget_us) ++missed_cpu;
      if (c > 200.0) ++over_200us_cpu;
      const double t = loop.state().t_s;
      if (std::abs(t - last_state_s - dt) > 1e-6) ++bad_periods;
      last_state_s = t;
      const hwall::control::ControllerStatus& st = loop.status();
      if (st.contact_time_s != last_onset_s) {
        last_onset_s = st.contact_time_s;
        ++onsets;
      }
      if (st.mode == Mode::kSafeStop && last_mode != Mode::kSafeStop) {
        ++safe_stops;
        std::printf("# unplanned SAFE_STOP at t %.3f s: %s (episode %zu, %s)\n", t, hwall::control::toString(st.fault), current,
                    episodes[current].target.kind == hwall::control::TargetKind::kDoor ? "a door" : "a wall");
      }
      last_mode = st.mode;
      // The operator's reset, as in bench_haptic_controller: once the arm rests for 0.5 s.
      if (st.mode == Mode::kSafeStop && loop.state().qdot_rad_s.cwiseAbs().maxCoeff() < 0.02) {
        if (!std::isfinite(still_since_s)) still_since_s = t;
        if (t - still_since_s >= 0.5) {
          if (loop.resetFault()) ++resets;
          else {
            loop.moveArm(loop.rig().config().q0_rad);
            ++arm_moves;
          }
          still_since_s = std::numeric_limits<double>::quiet_NaN();
        }
      } else {
        still_since_s = std::numeric_limits<double>::quiet_NaN();
      }
      if (rss_10pct_kB < 0 && t >= 0.1 * session_s) rss_10pct_kB = vmRss_kB();
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
    const long rss_end_kB = vmRss_kB();
    std::printf("# soak: %ld ticks, %ld controller contact onsets, %ld operator resets, %ld arm moves; update() max %.1f us "
                "wall, %.1f us CPU\n",
                ticks, onsets, resets, arm_moves, max_wall_us, max_cpu_us);
    std::printf("soak_sim_s: %.1f\n", loop.time_s());
    std::printf("soak_wall_s: %.1f\n", wall_s);
    std::printf("soak_sim_per_wall: %.3f   (sim seconds per wall second: > 1 is faster than real time)\n", loop.time_s() / wall_s);
    const hwall::control::TickTiming& timing = loop.status().timing;
    std::printf("soak_missed_deadlines: %u   (the controller's deadline monitor: update() work above "
                "update_work_budget_s %.0f us; longest %.1f us)\n",
                timing.deadline_misses, 1e6 * loop.controller().config().update_work_budget_s,
                1e6 * timing.update_work_max_s);
    std::printf("soak_late_periods: %u   (the controller's monitor: state periods above late_period_s; longest %.3f ms)\n",
                timing.late_periods, 1e3 * timing.period_max_s);
    std::printf("soak_ticks_over_budget_wall: %ld   (update() wall time > %.0f us)\n", missed_wall, budget_us);
    std::printf("soak_missed_deadlines_cpu: %ld   (update() thread CPU time > %.0f us)\n", missed_cpu, budget_us);
    std::printf("soak_ticks_over_200us_cpu: %ld\n", over_200us_cpu);
    std::printf("soak_bad_state_periods: %ld   (state stamp periods off the %.0f us step by > 1 us)\n", bad_periods, 1e6 * dt);
    std::printf("soak_unplanned_safe_stops: %ld\n", safe_stops);
    std::printf("soak_vmrss_start_kb: %ld\n", rss_start_kB);
    std::printf("soak_vmrss_10pct_kb: %ld\n", rss_10pct_kB);
    std::printf("soak_vmrss_end_kb: %ld\n", rss_end_kB);
    std::printf("soak_vmrss_growth_after_10pct_kb: %ld   (end - 10 %%: flat is ~0)\n", rss_end_kB - rss_10pct_kB);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_soak: %s\n", e.what());
    return 1;
  }
  return 0;
}
