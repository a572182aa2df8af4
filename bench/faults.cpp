// The injected faults of issue 11 (hwall::sim::faultCatalogue, docs/faults.md), each a short
// closed-loop touch on the realistic rig (launch_ros1/config/sim.yaml) and on the ideal rig
// (sim_ideal.yaml) in the same run: per fault the modes the controller went through, the mode
// at the end, the peak contact force (true palm force, 5-tick median, plus any scripted force
// on the board along -n), the peak true board speed, the board's yield, whether it recovered
// and whether every documented condition held; then faults_handled_pct (realistic rig) and
// ideal_faults_handled_pct.
//
//   build/bench/bench_faults [--only NAME] [--rig-only real|ideal]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "hwall/testing/demo_rig.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/fault_cases.hpp"

namespace {

std::string modes(const std::set<hwall::control::Mode>& m) {
  std::string s;
  for (hwall::control::Mode x : m) s += (s.empty() ? "" : ",") + std::string(hwall::control::toString(x));
  return s.empty() ? "-" : s;
}

// Runs the catalogue on one rig; prints the rows; returns the percentage handled.
double runAll(const char* label, const char* prefix, const hwall::sim::ClosedLoopConfig& config,
              const std::string& only) {
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(config.rig.urdf_path);
  auto map = std::make_shared<const hwall::map::ReachabilityLookup>(hwall::map::readMapFile(config.map_path));
  std::printf("# %s rig: fault phase modes_seen_during end_mode peak_contact_N peak_board_speed_mps yield_mm recovered "
              "handled [why not]\n", label);
  int handled = 0, total = 0;
  const auto begin = std::chrono::steady_clock::now();
  for (const hwall::sim::FaultCase& c : hwall::sim::faultCatalogue()) {
    if (!only.empty() && c.name != only) continue;
    const hwall::sim::FaultOutcome o = hwall::sim::runFaultCase(c, config, model, map);
    ++total;
    handled += o.handled ? 1 : 0;
    std::printf("# %s %-22s %-12s %-26s %-9s %8.2f %7.3f %7.2f %-3s %-3s %s\n", prefix, c.name.c_str(),
                hwall::sim::toString(c.phase), modes(o.modes_during_fault).c_str(), hwall::control::toString(o.end_mode),
                o.peak_contact_N, o.peak_board_speed_mps, 1e3 * o.yield_m, o.recovered ? "yes" : "no",
                o.handled ? "yes" : "no", o.failed.c_str());
    // One figure per fault and rig, for the figures block.
    std::printf("%sfault_%s_peak_contact_n: %.2f\n", prefix, c.name.c_str(), o.peak_contact_N);
    std::printf("%sfault_%s_peak_board_speed_mps: %.3f\n", prefix, c.name.c_str(), o.peak_board_speed_mps);
    std::printf("%sfault_%s_handled: %d   (end mode %s, %s; layer: %zu states dropped, %zu duplicated, %zu reordered, "
                "%zu sensor ticks, %zu commands lost, %zu targets lost, %zu flooded, %zu blanked, %zu force ticks)\n",
                prefix, c.name.c_str(), o.handled ? 1 : 0, hwall::control::toString(o.end_mode),
                o.recovered ? "recovered" : "NOT recovered", o.counters.states_dropped, o.counters.states_duplicated,
                o.counters.states_reordered, o.counters.sensor_ticks, o.counters.commands_lost, o.counters.targets_lost,
                o.counters.targets_flooded, o.counters.targets_blanked, o.counters.force_ticks);
    std::fflush(stdout);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const double pct = total > 0 ? 100.0 * handled / total : 0.0;
  std::printf("# %s rig: %d of %d faults handled in %.1f s wall\n", label, handled, total, wall_s);
  return pct;
}

}  // namespace

int main(int argc, char** argv) {
  std::string only, rig_only;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
      only = argv[++i];
    } else if (std::strcmp(argv[i], "--rig-only") == 0 && i + 1 < argc) {
      rig_only = argv[++i];
      if (rig_only != "real" && rig_only != "ideal") {
        std::fprintf(stderr, "--rig-only wants real or ideal, got '%s'\n", rig_only.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "usage: %s [--only FAULT_NAME] [--rig-only real|ideal]\n", argv[0]);
      return 2;
    }
  }
  try {
    std::printf("# faults: docs/faults.md; each a one-touch run (wall at base (0.80, 0, 0.40) m, yaw 0)\n");
    for (const hwall::sim::FaultCase& c : hwall::sim::faultCatalogue())
      std::printf("# documented %-22s %s\n", c.name.c_str(), c.documented.c_str());
    double real_pct = -1.0, ideal_pct = -1.0;
    if (rig_only != "ideal") {
      const hwall::sim::ClosedLoopConfig real = hwall::bench::demoLoopConfig();
      hwall::bench::printRig("faults, realistic", real.rig);
      real_pct = runAll("realistic", "", real, only);
    }
    if (rig_only != "real") {
      const hwall::sim::ClosedLoopConfig ideal = hwall::bench::idealLoopConfig();
      hwall::bench::printIdealRig("faults, ideal", ideal.rig);
      ideal_pct = runAll("ideal", "ideal_", ideal, only);
    }
    if (real_pct >= 0.0) std::printf("faults_handled_pct: %.1f   (realistic rig, sim.yaml)\n", real_pct);
    if (ideal_pct >= 0.0) std::printf("ideal_faults_handled_pct: %.1f   (ideal rig, sim_ideal.yaml)\n", ideal_pct);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_faults: %s\n", e.what());
    return 1;
  }
  return 0;
}
