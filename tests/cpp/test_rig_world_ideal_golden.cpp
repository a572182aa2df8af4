// The ideal rig (launch_ros1/config/sim_ideal.yaml: every realism part of RigWorld off) must
// behave exactly as RigWorld did before the realism parts existed (commit 8230a52): a fixed
// sequence of torque commands, an external push, a gap in the commands (stale: zero torque)
// and a rejected NaN command are replayed, and every 5th state must equal the recording
// tests/cpp/data/rig_world_ideal_golden.txt, made by the RigWorld of 8230a52 from the same
// sequence, to 1e-9 (same machine and libraries: in practice bit for bit).
//
// To regenerate (only when a change of the ideal rig's behaviour is intended and explained in
// the commit): HWALL_REGENERATE_RIG_GOLDEN=1 build/tests/test_rig_world_ideal_golden
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

const std::string kIdealYaml = std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim_ideal.yaml";
const std::string kGolden = std::string(HWALL_SOURCE_DIR) + "/tests/cpp/data/rig_world_ideal_golden.txt";
constexpr int kSteps = 600;
constexpr int kEvery = 5;

hwall::sim::RigWorldConfig idealRig() {
  hwall::sim::RigWorldConfig base;
  base.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  return hwall::sim::loadRigWorldConfigFile(kIdealYaml, base);
}

// The recorded run, one line per kEvery-th step: t, q[7], qdot[7], tau_measured[7],
// tau_transmitted[7], tau_applied[7], stale, clamped.
std::vector<std::vector<double>> run() {
  hwall::sim::RigWorld rig(idealRig());
  std::vector<std::vector<double>> rows;
  Eigen::VectorXd tau(7);
  // Roughly the home pose's gravity torques (joint 2 and 4 carry the arm) plus a sinusoid
  // per joint, so that every joint moves; joint 1 is driven past its effort limit once.
  const double g[7] = {0.0, 28.0, 0.0, -12.0, 0.0, 0.8, 0.0};
  for (int k = 0; k < kSteps; ++k) {
    const double t = rig.time_s();
    for (int j = 0; j < 7; ++j) tau[j] = g[j] + 3.0 * std::sin(2.0 * M_PI * (1.0 + j) * t + j);
    if (k >= 100 && k < 110) tau[0] = 400.0;  // beyond the effort limit: clamped
    if (k < 350 || k >= 380) rig.setJointTorqueCommand(tau);  // a 30 ms gap: stale, zero torque
    if (k == 420) {
      Eigen::VectorXd bad = tau;
      bad[3] = std::nan("");
      rig.setJointTorqueCommand(bad);  // rejected: zero torque until the next command
    }
    if (k >= 200 && k < 300) rig.applyExternalForce("panel", Eigen::Vector3d(0.0, 15.0, -10.0));
    const hwall::sim::RigState& s = rig.step();
    if (k % kEvery) continue;
    std::vector<double> row{s.time_s};
    for (const Eigen::VectorXd* v : {&s.q_rad, &s.qdot_rad_s, &s.tau_measured_Nm, &s.tau_transmitted_Nm, &s.tau_applied_Nm})
      for (int j = 0; j < 7; ++j) row.push_back((*v)[j]);
    row.push_back(s.command_stale ? 1.0 : 0.0);
    row.push_back(s.command_clamped ? 1.0 : 0.0);
    rows.push_back(row);
  }
  return rows;
}

TEST(RigWorldIdealGolden, TheIdealRigReproducesTheRecordedRun) {
  const std::vector<std::vector<double>> rows = run();
  if (std::getenv("HWALL_REGENERATE_RIG_GOLDEN")) {
    std::ofstream out(kGolden);
    char buffer[32];
    for (const auto& row : rows) {
      for (std::size_t i = 0; i < row.size(); ++i) {
        std::snprintf(buffer, sizeof buffer, "%.17g", row[i]);
        out << (i ? " " : "") << buffer;
      }
      out << "\n";
    }
    GTEST_SKIP() << "regenerated " << kGolden;
  }
  std::ifstream in(kGolden);
  ASSERT_TRUE(in) << "cannot read " << kGolden;
  std::string line;
  std::size_t r = 0;
  while (std::getline(in, line)) {
    ASSERT_LT(r, rows.size()) << "the recording has more rows than the run";
    std::istringstream fields(line);
    double expected = 0.0;
    std::size_t i = 0;
    while (fields >> expected) {
      ASSERT_LT(i, rows[r].size());
      ASSERT_NEAR(rows[r][i], expected, 1e-9) << "row " << r << " (t = " << rows[r][0] << " s), value " << i;
      ++i;
    }
    ASSERT_EQ(i, rows[r].size()) << "row " << r;
    ++r;
  }
  EXPECT_EQ(r, rows.size());
}

}  // namespace
