// Stalled goal (issue 11, deliverable 6): the board blocked on its way to its goal, through
// hwall::sim::ClosedLoop with the demo's controller (controller.yaml), on the realistic rig
// (launch_ros1/config/sim.yaml; figures stalled_goal_*) and on the ideal rig (sim_ideal.yaml;
// figures ideal_stalled_goal_*) in the same run. Cases:
//   obstacle  seeded static-wall targets (reachable on the map, 0.2 to 0.45 m from the
//             board's start) with an obstacle across the way: a padded plane (5 kN/m, 100 N s/m,
//             on board_link at the panel centre) placed 30 to 70 % of the way, its normal drawn
//             within 60 deg of the path's direction (any side: the board meets it with its
//             face, its back, its edge or obliquely; the direction is printed as its angle to
//             the board's normal); the board meets it and must stop;
//   hip_wall  issue 11's hip-height walls (base z 0.04 m) at a few places in front of the robot:
//             whatever stops them short (the cart, a joint limit) is the case's obstacle.
// Per case: the board's speed when it met the obstacle, the obstacle's peak force on it, the
// moment the board stops progressing, from the TRUTH (the first time DART's
// panel came within 1 mm of the distance to the goal it then stayed at, measured at the
// report), and the controller's report (status.goal_stalled first true). A board blocked on
// its face is a blocked goal too: the observer sees the obstacle's push as a hand (HOLD short
// of the goal), and the report must come all the same (goal_monitor.hpp); such cases count,
// and say "in HOLD". Printed:
//   stalled_goal_detect_s   the largest report delay over the cases that stalled
//   per case: where, how far short, the delay, and whether a 30 N push of a user on the
//   stalled board (along -n, 0.5 s) was detected as contact (mode HOLD; a board already in
//   HOLD against its obstacle says so and does not count for the push).
// Cases in which the board reached its goal (a hip wall the arm can reach) say so and do not
// count; a case whose arm ends in SAFE_STOP first (the obstacle met at speed) is counted apart
// (stalled_goal_safe_stops); a case not reported within 6 s is a miss (stalled_goal_missed).
//
//   build/bench/bench_stalled_goal [--cases N] [--seed S] [--rig-only real|ideal] [--trace]
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/sim/closed_loop.hpp"

namespace {

using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::TargetKind;

struct Obstacle {  // a plane: points p with n . (p - point) > 0 are inside it
  Eigen::Vector3d point_Base_m;
  Eigen::Vector3d n_Base;
};

struct Case {
  std::string name;
  Eigen::Vector3d goal_m;
  double yaw_rad = 0.0;
  std::optional<Obstacle> obstacle;
};

struct Outcome {
  bool stalled = false;
  bool reached = false;
  bool safe_stop = false;  // the arm stopped (SAFE_STOP) before any report: no stall to report
  bool contact_at_report = false;  // the obstacle pushed on the board's face: taken for a hand (HOLD)
  double short_m = 0.0;
  double detect_s = 0.0;
  double impact_speed_mps = 0.0;   // the board's speed the tick it first entered the obstacle
  double peak_obstacle_N = 0.0;    // the obstacle's largest force on the board
  bool push_detected = false;
  Mode mode_at_report = Mode::kIdle;
  Mode mode_at_end = Mode::kIdle;
  int fault_at_end = 0;
};

// A padded obstacle (a box with foam on it): a 50 kN/m plane met at 0.4 m/s tripped a joint
// velocity limit (SAFE_STOP) on the rebound, which is no stall.
constexpr double kObstacleStiffness_N_per_m = 5000.0;
constexpr double kObstacleDamping_Ns_per_m = 100.0;

// A board this close to the case's goal with board_arrived has reached it (board_arrived alone
// holds too where a HOLD short of the goal has stopped its reference).
constexpr double kReached_m = 0.005;

bool g_trace = false;  // --trace: every 20 ms of each case (investigations)

Outcome run(const hwall::sim::ClosedLoopConfig& config, const Case& c) {
  hwall::sim::ClosedLoop loop(config);
  for (int i = 0; i < 200; ++i) loop.tick();  // settle
  HapticTarget t;
  t.kind = TargetKind::kStaticWall;
  t.target_id = 1;
  t.wall_yaw_rad = c.yaw_rad;
  t.p_BaseContact_m = c.goal_m;
  loop.streamTarget(t);
  std::vector<double> time_s, distance_m;
  Outcome out;
  const auto obstacleForce = [&] {
    if (!c.obstacle) return;
    const Eigen::Vector3d p = loop.truth().X_BasePanel.translation();
    const double depth = c.obstacle->n_Base.dot(p - c.obstacle->point_Base_m);
    if (depth <= 0.0) return;
    const double into_mps = c.obstacle->n_Base.dot(loop.truth().v_BasePanel_mps);
    const double f_N = std::max(0.0, kObstacleStiffness_N_per_m * depth + kObstacleDamping_Ns_per_m * into_mps);
    if (out.peak_obstacle_N == 0.0 && f_N > 0.0) out.impact_speed_mps = loop.truth().v_BasePanel_mps.norm();
    out.peak_obstacle_N = std::max(out.peak_obstacle_N, f_N);
    loop.applyExternalForce("board_link", -f_N * c.obstacle->n_Base, Eigen::Vector3d(0.0, 0.0, 0.0025));
  };
  const int max_ticks = 6000;
  int report_tick = -1;
  for (int k = 0; k < max_ticks; ++k) {
    obstacleForce();
    loop.tick();
    time_s.push_back(loop.time_s());
    distance_m.push_back((loop.truth().X_BasePanel.translation() - c.goal_m).norm());
    if (g_trace && k % 20 == 0)
      std::printf("# trace %s t %.3f mode %s contact %d fault %s goal_error %.4f m (truth %.4f) speed %.4f m/s f_est %.2f N\n",
                  c.name.c_str(), loop.time_s(), hwall::control::toString(loop.status().mode), loop.status().in_contact ? 1 : 0,
                  hwall::control::toString(loop.status().fault), loop.status().goal_error_m, distance_m.back(),
                  loop.truth().v_BasePanel_mps.norm(), loop.status().wrench.normal_force_N);
    if (loop.status().goal_stalled) {
      report_tick = k;
      break;
    }
    if (loop.status().mode == Mode::kSafeStop) {
      out.safe_stop = true;
      out.short_m = distance_m.back();
      out.mode_at_end = loop.status().mode;
      out.fault_at_end = static_cast<int>(loop.status().fault);
      return out;
    }
    // Reached: arrived (board_arrived) at the case's goal, not at the end of a stop short of it.
    if (loop.status().board_arrived && k > 100 && distance_m.back() < kReached_m) {
      out.reached = true;
      out.short_m = distance_m.back();
      return out;
    }
  }
  if (report_tick < 0) {
    out.short_m = distance_m.back();
    out.mode_at_end = loop.status().mode;
    out.fault_at_end = static_cast<int>(loop.status().fault);
    return out;
  }
  out.stalled = true;
  out.mode_at_report = loop.status().mode;
  out.contact_at_report = loop.status().in_contact;
  out.short_m = distance_m.back();
  std::size_t stop = distance_m.size() - 1;
  for (std::size_t i = 0; i < distance_m.size(); ++i) {
    if (distance_m[i] <= out.short_m + 1e-3) {
      stop = i;
      break;
    }
  }
  out.detect_s = time_s.back() - time_s[stop];
  // A user pushes the stalled board: 30 N along -n for 0.5 s (a board in contact already
  // cannot show a new one).
  if (out.contact_at_report) return out;
  for (int k = 0; k < 500; ++k) {
    obstacleForce();
    const Eigen::Vector3d n = loop.truth().X_BasePanel.linear().col(2);
    loop.applyExternalForce("board_link", -30.0 * n, Eigen::Vector3d(0.0, 0.0, 0.0025));
    loop.tick();
    out.push_detected = out.push_detected || loop.status().in_contact;
  }
  return out;
}

// The cases, drawn once (on the realistic rig's start and map) and run on both rigs.
std::vector<Case> makeCases(const hwall::sim::ClosedLoopConfig& config, int cases, unsigned seed) {
  std::vector<Case> all;
  {
    // The board's start on the demo rig (home posture) is about (0.805, 0, 0.487), facing +x.
    hwall::sim::ClosedLoop probe(config);
    probe.tick();
    const Eigen::Vector3d start = probe.truth().X_BasePanel.translation();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int made = 0;
    for (int attempt = 0; made < cases && attempt < 1000; ++attempt) {
      const Eigen::Vector3d goal = start + Eigen::Vector3d(-0.1 + 0.2 * u(rng), -0.4 + 0.8 * u(rng), -0.3 + 0.6 * u(rng));
      const double yaw = (-20.0 + 40.0 * u(rng)) * M_PI / 180.0;
      const double travel = (goal - start).norm();
      if (travel < 0.2 || travel > 0.45) continue;
      const auto r = probe.map().lookup(probe.map().map().yaw_samples_rad[probe.map().snap(yaw).sample_index], goal);
      if (!r.reachable) continue;
      const double fraction = 0.3 + 0.4 * u(rng);
      const Eigen::Vector3d way = (goal - start).normalized();
      // The obstacle's normal: within 60 deg of the way, about a random axis across it.
      const double tilt_rad = (60.0 * M_PI / 180.0) * u(rng);
      const double spin_rad = 2.0 * M_PI * u(rng);
      const Eigen::Vector3d across = Eigen::AngleAxisd(spin_rad, way) * way.unitOrthogonal();
      const Eigen::Vector3d n = (std::cos(tilt_rad) * way + std::sin(tilt_rad) * across).normalized();
      Case c{"obstacle_" + std::to_string(made), goal, yaw, Obstacle{start + fraction * (goal - start), n}};
      all.push_back(c);
      ++made;
    }
  }
  // Hip-height walls (base z 0.04 m, issue 11) on the map, at a few places and yaws.
  {
    hwall::sim::ClosedLoop probe(config);
    for (double x : {0.55, 0.75})
      for (double y : {-0.3, 0.0, 0.3})
        for (double yaw_deg : {-30.0, 30.0}) {
          const Eigen::Vector3d p(x, y, 0.04);
          const double yaw = yaw_deg * M_PI / 180.0;
          const auto r = probe.map().lookup(probe.map().map().yaw_samples_rad[probe.map().snap(yaw).sample_index], p);
          if (r.reachable) all.push_back(Case{"hip_wall", p, yaw, std::nullopt});
        }
  }
  return all;
}

void runRig(const char* prefix, const char* label, const hwall::sim::ClosedLoopConfig& config,
            const std::vector<Case>& all) {
  double detect_max_s = 0.0;
  int stalled = 0, in_hold = 0, pushes = 0, pushes_detected = 0, missed = 0, safe_stops = 0;
  for (const Case& c : all) {
    const Outcome o = run(config, c);
    std::printf("# %s: case %-11s goal (%.3f, %.3f, %.3f) yaw %5.1f deg: ", label, c.name.c_str(), c.goal_m.x(),
                c.goal_m.y(), c.goal_m.z(), c.yaw_rad * 180.0 / M_PI);
    if (c.obstacle) {
      // The obstacle's normal against the board's (the goal's yaw; the board turns on its way).
      const Eigen::Vector3d n_board(std::cos(c.yaw_rad), std::sin(c.yaw_rad), 0.0);
      // 0 deg: it pushes on the face (along -n), 90: in the board's plane, 180: on its back.
      std::printf("obstacle pushing %3.0f deg off the face's -n, met at %.3f m/s, peak %.0f N; ",
                  std::acos(std::clamp(c.obstacle->n_Base.dot(n_board), -1.0, 1.0)) * 180.0 / M_PI,
                  o.impact_speed_mps, o.peak_obstacle_N);
    }
    if (o.stalled) {
      ++stalled;
      in_hold += o.contact_at_report ? 1 : 0;
      detect_max_s = std::max(detect_max_s, o.detect_s);
      std::printf("stalled %.1f mm short in %s, reported %.3f s after it stopped; ", 1e3 * o.short_m,
                  hwall::control::toString(o.mode_at_report), o.detect_s);
      if (o.contact_at_report) {
        std::printf("blocked on its face (the obstacle taken for a hand): no push test\n");
      } else {
        ++pushes;
        pushes_detected += o.push_detected ? 1 : 0;
        std::printf("user's 30 N push %s\n", o.push_detected ? "detected as contact" : "NOT detected");
      }
    } else if (o.safe_stop) {
      ++safe_stops;
      std::printf("SAFE_STOP (%s) %.1f mm short before any report: not counted\n",
                  hwall::control::toString(static_cast<hwall::control::Fault>(o.fault_at_end)), 1e3 * o.short_m);
    } else if (o.reached) {
      std::printf("reached its goal (%.1f mm), no stall: not counted\n", 1e3 * o.short_m);
    } else {
      ++missed;
      std::printf("NOT reported in 6 s, %.1f mm short (mode %s, fault %d)\n", 1e3 * o.short_m,
                  hwall::control::toString(o.mode_at_end), o.fault_at_end);
    }
  }
  std::printf("%sstalled_goal_cases: %d   (%s rig; %d of them held in HOLD against the obstacle)\n", prefix, stalled,
              label, in_hold);
  // No stalled case, no delay to report (not a 0 s detection).
  if (stalled > 0)
    std::printf("%sstalled_goal_detect_s: %.3f   (max over the stalled cases: report - the truth's stop; target <= 0.5)\n",
                prefix, detect_max_s);
  else
    std::printf("%sstalled_goal_detect_s: nan   (no case stalled: each was reached or missed)\n", prefix);
  std::printf("%sstalled_goal_missed: %d\n", prefix, missed);
  std::printf("%sstalled_goal_safe_stops: %d   (cases whose arm stopped in SAFE_STOP against the obstacle before a report)\n",
              prefix, safe_stops);
  std::printf("%sstalled_goal_push_detected: %d/%d\n", prefix, pushes_detected, pushes);
}

}  // namespace

int main(int argc, char** argv) {
  int cases = 12;
  unsigned seed = 11;
  std::string rig_only;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--cases") && i + 1 < argc) cases = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = static_cast<unsigned>(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--trace")) g_trace = true;
    else if (!std::strcmp(argv[i], "--rig-only") && i + 1 < argc && (!std::strcmp(argv[i + 1], "real") || !std::strcmp(argv[i + 1], "ideal"))) rig_only = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--cases N] [--seed S] [--rig-only real|ideal] [--trace]\n", argv[0]);
      return 2;
    }
  }
  const hwall::sim::ClosedLoopConfig real = hwall::bench::demoLoopConfig();
  const hwall::sim::ClosedLoopConfig ideal = hwall::bench::idealLoopConfig();
  std::printf("# controller: %s; stall_window_s %.3f\n", hwall::bench::demoControllerConfigPath().c_str(),
              real.controller.stall_window_s);
  const std::vector<Case> all = makeCases(real, cases, seed);
  if (rig_only != "ideal") {
    hwall::bench::printRig("bench_stalled_goal, realistic", real.rig);
    runRig("", "realistic", real, all);
  }
  if (rig_only != "real") {
    hwall::bench::printIdealRig("bench_stalled_goal, ideal", ideal.rig);
    runRig("ideal_", "ideal", ideal, all);
  }
  return 0;
}
