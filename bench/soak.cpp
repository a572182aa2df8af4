// Soak (issue 11, deliverable 4): one long simulated session on the realistic rig
// (launch_ros1/config/sim.yaml) of random (seeded) touches and doors, as fast as the machine
// goes, with a deadline monitor on every tick. The user walks to each wall, turns, looks,
// reaches (0.5 to 0.8 s), pushes (10 to 40 N), releases and lowers the hand; every fourth
// episode is a revolving door that the user swings open 15 to 30 deg. The touch points are
// the quick-user population's (hwall::sim::drawQuickUsers: heights, places, wall yaws between
// the map's samples, hip-height walls). The VR side streams each episode's target from the
// start of its walk.
//
// Deadline: the controller's promise is that its control-thread calls of one tick
// (applyTarget of the targets that arrived, update()) finish within update_work_budget_s
// (controller.yaml, 0.5 ms: half the 1 kHz period, the rest is the node's receiving and
// sending). This loop runs faster than real time on a shared, non-real-time machine: nobody
// waits on the wall clock, and the scheduler gives the CPU to other processes in mid-tick
// (five builds on two cores). A miss is therefore counted on the tick's own work
// (ClosedLoop's TickCost.own_work_us): its wall time if it blocked (a voluntary context
// switch, a page fault with I/O), else its thread CPU time. A tick that computes too long, or
// blocks (a major page fault, a lock), is a miss; a tick that did not block but lost its CPU
// to another process, an interrupt or the hypervisor (a paused vCPU shows no switch in the
// guest) is counted apart as the machine's
// (soak_ticks_preempted_over_budget), and the raw wall-time count is printed too
// (soak_ticks_over_budget_wall). soak_missed_deadlines is the controller's own deadline
// monitor (status().timing.deadline_misses, fed by ClosedLoop with the own work); the bench
// recounts it from the TickCosts (soak_missed_deadlines_recount) and prints the worst tick with
// its context. soak_late_periods: the monitor's state periods above late_period_s (the sim's
// stamps are exact: 0 unless the controller is fed a bad period). A SAFE_STOP is unplanned
// (no fault is injected); the operator resets it once the arm rests so that the session goes
// on, and it is counted with its episode (a wall or a door) and fault.
// Memory: VmRSS at the start (after the loop is built), after 10 % of the session and at the
// end. The loop keeps no per-tick record (ClosedLoopConfig::keep_update_times = false).
//
//   build/bench/bench_soak [--duration-s S (default 3600)] [--seed N] [--budget-us US (default
//                          controller.yaml's update_work_budget_s)]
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

#include "hwall/testing/demo_rig.hpp"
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
  double budget_us = 0.0;  // 0: the controller's update_work_budget_s
  double trace_from_s = -1.0, trace_to_s = -1.0;  // --trace FROM TO: one line per 5 ms of sim time
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--duration-s") == 0 && i + 1 < argc) {
      duration_s = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--trace") == 0 && i + 2 < argc) {
      trace_from_s = std::atof(argv[++i]);
      trace_to_s = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--budget-us") == 0 && i + 1 < argc) {
      budget_us = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--duration-s S > 10 (default 3600)] [--seed N] [--budget-us US > 0 (default "
                           "update_work_budget_s)] [--trace FROM_S TO_S]\n",
                   argv[0]);
      return 2;
    }
  }
  if (!(duration_s > 10.0) || !(budget_us >= 0.0)) {
    std::fprintf(stderr, "bench_soak: --duration-s must be > 10 s and --budget-us > 0\n");
    return 2;
  }
  try {
    hwall::sim::ClosedLoopConfig config = hwall::bench::demoLoopConfig();
    config.keep_update_times = false;
    // The controller's calls as the node's control thread runs them: SCHED_FIFO when permitted.
    config.realtime_calls_priority = 80;
    if (budget_us == 0.0) budget_us = 1e6 * config.controller.update_work_budget_s;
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
    long ticks = 0, missed_wall = 0, missed_cpu = 0, missed_own = 0, preempted_over = 0, over_200us_cpu = 0, bad_periods = 0;
    long faulted_ticks = 0, major_fault_ticks = 0;
    long wall_over_blocked = 0, wall_over_preempted = 0, wall_over_unswitched = 0;
    long safe_stops = 0, resets = 0, arm_moves = 0, onsets = 0;
    // The collision reaction (collision_reaction.hpp): its onsets, those with no true contact
    // (palm or forearm on the board) in the last kTrueContactTicks, and the observer's largest
    // force out of contact with none (what the collision thresholds must stay above), with the
    // reference's speed below / above contact_moving_speed_mps (the thresholds' two cases).
    constexpr long kTrueContactTicks = 50;
    long collisions = 0, false_collisions = 0, ticks_since_true_contact = kTrueContactTicks;
    double free_force_max_rest_N = 0.0, free_force_max_moving_N = 0.0;
    bool last_collision = false;
    double max_wall_us = 0.0, max_cpu_us = 0.0, still_since_s = std::numeric_limits<double>::quiet_NaN();
    double last_state_s = loop.state().t_s, last_onset_s = loop.status().contact_time_s;
    Mode last_mode = loop.status().mode;
    const double dt = config.rig.time_step_s;
    Eigen::Vector3d last_ref_m = loop.status().X_BasePanelRef.translation();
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
      const hwall::sim::TickCost& cost = loop.lastTickCost();
      const double w = cost.wall_us, c = cost.cpu_us;
      max_wall_us = std::max(max_wall_us, w);
      max_cpu_us = std::max(max_cpu_us, c);
      if (w > budget_us) ++missed_wall;
      if (c > budget_us) ++missed_cpu;
      if (cost.own_work_us > budget_us) ++missed_own;
      else if (w > budget_us) ++preempted_over;
      if (w > budget_us) {
        if (cost.voluntary_switches > 0) ++wall_over_blocked;
        else if (cost.involuntary_switches > 0) ++wall_over_preempted;
        else ++wall_over_unswitched;
      }
      if (c > 200.0) ++over_200us_cpu;
      if (cost.minor_faults + cost.major_faults > 0) ++faulted_ticks;
      if (cost.major_faults > 0) ++major_fault_ticks;
      const double t = loop.state().t_s;
      if (std::abs(t - last_state_s - dt) > 1e-6) ++bad_periods;
      last_state_s = t;
      const hwall::control::ControllerStatus& st = loop.status();
      if (t >= trace_from_s && t <= trace_to_s && ticks % 5 == 0) {
        // Where the arm is near its joint speed limits: the fastest joint against its limit.
        const Eigen::VectorXd& qd = loop.state().qdot_rad_s;
        const Eigen::VectorXd& lim = loop.model().limits().velocity_rad_s;
        Eigen::Index j = 0;
        (qd.cwiseAbs().cwiseQuotient(lim)).maxCoeff(&j);
        const hwall::sim::LoopTruth& tr = loop.truth();
        std::printf("# trace t %.3f %s fault '%s' contact %d f_perp est %.1f true %.1f palm_on %d board %.3f m/s "
                    "p [%.3f %.3f %.3f] ref [%.3f %.3f %.3f] joint %ld at %.2f of its limit\n",
                    t, hwall::control::toString(st.mode), hwall::control::toString(st.fault), st.in_contact ? 1 : 0,
                    st.wrench.normal_force_N, tr.f_perp_N, tr.palm_on_board ? 1 : 0, tr.v_BasePanel_mps.norm(),
                    tr.X_BasePanel.translation().x(), tr.X_BasePanel.translation().y(), tr.X_BasePanel.translation().z(),
                    st.X_BasePanelRef.translation().x(), st.X_BasePanelRef.translation().y(),
                    st.X_BasePanelRef.translation().z(), static_cast<long>(j) + 1, std::abs(qd[j]) / lim[j]);
      }
      if (st.contact_time_s != last_onset_s) {
        last_onset_s = st.contact_time_s;
        ++onsets;
      }
      {
        const hwall::sim::LoopTruth& tr = loop.truth();
        ticks_since_true_contact = tr.palm_on_board || tr.forearm_on_board ? 0 : ticks_since_true_contact + 1;
        const bool none = ticks_since_true_contact >= kTrueContactTicks;
        if (st.collision && !last_collision) {
          ++collisions;
          if (none) ++false_collisions;
          std::printf("# collision at t %.3f s: %.1f N (%s), mode %s, episode %zu\n", t, st.collision_force_N,
                      none ? "no true contact: a false one" : tr.forearm_on_board ? "the forearm on the board" : "the palm on the board",
                      hwall::control::toString(st.mode), current);
        }
        last_collision = st.collision;
        if (none && !st.in_contact && st.mode != Mode::kSafeStop && st.wrench.valid) {
          const double f_N = st.wrench.F_Base.head<3>().norm();
          const bool moving = (st.X_BasePanelRef.translation() - last_ref_m).norm() / dt >
                              loop.controller().config().contact_moving_speed_mps;
          double& f_max = moving ? free_force_max_moving_N : free_force_max_rest_N;
          f_max = std::max(f_max, f_N);
        }
        last_ref_m = st.X_BasePanelRef.translation();
      }
      if (st.mode == Mode::kSafeStop && last_mode != Mode::kSafeStop) {
        ++safe_stops;
        const HapticTarget& et = episodes[current].target;
        std::printf("# unplanned SAFE_STOP at t %.3f s: %s (episode %zu, %s at base [%.3f %.3f %.3f] m, target %u, started "
                    "at %.3f s)\n",
                    t, hwall::control::toString(st.fault), current,
                    et.kind == hwall::control::TargetKind::kDoor ? "a door" : "a static wall", et.p_BaseContact_m.x(),
                    et.p_BaseContact_m.y(), et.p_BaseContact_m.z(), et.target_id, episodes[current].start_s);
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
    const hwall::sim::TickCost& worst = loop.worstTickCost();
    std::printf("# the controller's calls ran %s\n",
                loop.realtimeCallsGranted() ? "SCHED_FIFO 80 (as the node's control thread)"
                                            : "SCHED_OTHER (SCHED_FIFO refused: other processes may preempt a tick)");
    std::printf("# worst tick (CPU) at t %.3f s: %.1f us CPU (%.1f applyTarget, %d target(s)%s), %.1f us wall, own work "
                "%.1f us; %ld minor / %ld major page faults, %ld voluntary / %ld involuntary switches; mode %s -> %s%s\n",
                worst.t_s, worst.cpu_us, worst.apply_cpu_us, worst.targets_applied, worst.target_changed ? ", a new one" : "",
                worst.wall_us, worst.own_work_us, worst.minor_faults, worst.major_faults, worst.voluntary_switches,
                worst.involuntary_switches, hwall::control::toString(worst.mode_before),
                hwall::control::toString(worst.mode_after), worst.gap ? ", a gap" : "");
    std::printf("soak_missed_deadlines: %u   (the controller's deadline monitor: a tick's own work above "
                "update_work_budget_s %.0f us; longest %.1f us)\n",
                timing.deadline_misses, 1e6 * loop.controller().config().update_work_budget_s,
                1e6 * timing.update_work_max_s);
    std::printf("soak_missed_deadlines_recount: %ld   (own work > %.0f us, counted by the bench)\n", missed_own, budget_us);
    std::printf("soak_ticks_preempted_over_budget: %ld   (wall > %.0f us while the thread did not block and used less "
                "CPU: another process, an interrupt or the hypervisor had its CPU; the machine's, not the controller's)\n",
                preempted_over, budget_us);
    std::printf("# ticks with wall > %.0f us: %ld blocked (voluntary switch), %ld preempted by another process "
                "(involuntary switch), %ld without any switch (interrupts or the hypervisor's steal)\n",
                budget_us, wall_over_blocked, wall_over_preempted, wall_over_unswitched);
    std::printf("soak_ticks_page_faulting: %ld   (ticks with a page fault in the controller's calls; %ld with I/O)\n",
                faulted_ticks, major_fault_ticks);
    std::printf("soak_late_periods: %u   (the controller's monitor: state periods above late_period_s; longest %.3f ms)\n",
                timing.late_periods, 1e3 * timing.period_max_s);
    std::printf("soak_ticks_over_budget_wall: %ld   (the calls' wall time > %.0f us, preemption included)\n", missed_wall,
                budget_us);
    std::printf("soak_missed_deadlines_cpu: %ld   (the calls' thread CPU time > %.0f us)\n", missed_cpu, budget_us);
    std::printf("soak_ticks_over_200us_cpu: %ld\n", over_200us_cpu);
    std::printf("soak_bad_state_periods: %ld   (state stamp periods off the %.0f us step by > 1 us)\n", bad_periods, 1e6 * dt);
    std::printf("soak_unplanned_safe_stops: %ld\n", safe_stops);
    std::printf("soak_collisions: %ld   (collision reactions; %ld with no palm or forearm on the board in the last %ld "
                "ticks: false ones)\n",
                collisions, false_collisions, kTrueContactTicks);
    std::printf("soak_free_force_est_max_n: %.1f at rest, %.1f moving   (the observer's |f| out of contact with no true "
                "contact for %ld ticks; the reference slower / faster than contact_moving_speed_mps; collision thresholds "
                "%.0f / %.0f N)\n",
                free_force_max_rest_N, free_force_max_moving_N, kTrueContactTicks,
                loop.controller().config().collision_threshold_N, loop.controller().config().collision_threshold_moving_N);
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
