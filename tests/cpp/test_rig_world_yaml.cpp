// The rig configuration's one field list (rig_world_fields.hpp) and its YAML loader
// (rig_world_yaml.hpp): the demo's launch_ros1/config/sim.yaml loads into the values it
// writes, every field of the list is read, and bad files are refused with the file, line,
// field and range in the message.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "hwall/sim/rig_world_fields.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

using hwall::sim::RigConfigFileError;
using hwall::sim::RigWorldConfig;

const std::string kSimYaml = std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim.yaml";

RigWorldConfig base() {
  RigWorldConfig c;
  c.urdf_path = "rig.urdf";
  return c;
}

std::string errorOf(const std::string& yaml) {
  try {
    hwall::sim::parseRigWorldConfig(yaml, "test.yaml", base());
  } catch (const RigConfigFileError& e) {
    return e.what();
  }
  return "";
}

TEST(RigWorldYaml, TheDemosSimYamlLoadsItsValues) {
  const RigWorldConfig c = hwall::sim::loadRigWorldConfigFile(kSimYaml, base());
  EXPECT_EQ(c.urdf_path, "rig.urdf");  // sim.yaml leaves it to the launch file
  EXPECT_DOUBLE_EQ(c.time_step_s, 0.001);
  ASSERT_EQ(c.q0_rad.size(), 7);
  EXPECT_NEAR(c.q0_rad[1], 30.0 * M_PI / 180.0, 1e-15);
  ASSERT_EQ(c.joint_damping_Nm_s_rad.size(), 7);
  EXPECT_DOUBLE_EQ(c.joint_damping_Nm_s_rad[4], 0.3);
  ASSERT_EQ(c.joint_coulomb_friction_Nm.size(), 7);
  EXPECT_DOUBLE_EQ(c.joint_coulomb_friction_Nm[6], 0.05);
  EXPECT_DOUBLE_EQ(c.torque_sensor.noise_sigma_Nm, 0.05);
  EXPECT_DOUBLE_EQ(c.torque_sensor.resolution_Nm, 0.01);
  EXPECT_EQ(c.torque_sensor.bias_Nm.size(), 7);
  EXPECT_TRUE(c.room.enabled);
  EXPECT_TRUE(hwall::sim::validateRigWorldConfig(c).empty());
}

TEST(RigWorldYaml, EveryFieldOfTheListIsRead) {
  const std::string yaml =
      "urdf_path: other.urdf\ntime_step_s: 0.002\nq0_rad: [1, 2, 3, 4, 5, 6, 7]\n"
      "joint_damping_Nm_s_rad: [1, 1, 1, 1, 1, 1, 1]\njoint_coulomb_friction_Nm: [2, 2, 2, 2, 2, 2, 2]\n"
      "command_timeout_s: 0.5\ntorque_sensor: {noise_sigma_Nm: 0.1, resolution_Nm: 0.2, bias_Nm: [3, 3, 3, 3, 3, 3, 3]}\n"
      "random_link_mass_error: 0.25\nlink_mass_scale: {iiwa_link_4: 1.5}\nseed: 9\nself_collision: false\nroom: false\n"
      "elastic_joints: {enabled: true, stiffness_Nm_rad: [1, 1, 1, 1, 1, 1, 1], damping_Nm_s_rad: [1, 1, 1, 1, 1, 1, 1],"
      " motor_inertia_kg_m2: [1, 1, 1, 1, 1, 1, 1], torque_feedback_gain: 2, reported_position: link}\n"
      "command_link: {enabled: true, delay_min_s: 0.002, delay_max_s: 0.003, loss_probability: 0.1}\n"
      "torque_rate_limit_Nm_s: [9, 9, 9, 9, 9, 9, 9]\n"
      "safety: {enabled: true, joint_torque_limit_Nm: [5, 5, 5, 5, 5, 5, 5], cartesian_speed_limit_mps: 1.0,"
      " stop_category: 0, stop1_damping_Nm_s_rad: 10, stop1_rest_speed_rad_s: 0.1, stop1_max_duration_s: 1}\n"
      "brakes: true\n";
  const RigWorldConfig c = hwall::sim::parseRigWorldConfig(yaml, "test.yaml", base());
  // Every field differs from the defaults: the loader read each one the list names.
  const std::vector<std::string> changed = hwall::sim::rigWorldDifferences(base(), c);
  EXPECT_EQ(changed.size(), hwall::sim::rigWorldFieldNames().size());
  EXPECT_EQ(c.link_mass_scale.at("iiwa_link_4"), 1.5);
  EXPECT_EQ(c.seed, 9u);
  EXPECT_FALSE(c.room.enabled);
  EXPECT_DOUBLE_EQ(c.torque_sensor.bias_Nm[6], 3.0);
}

TEST(RigWorldYaml, DifferencesNameTheFieldAndBothValues) {
  RigWorldConfig variant = base();
  variant.random_link_mass_error = 0.05;
  const std::vector<std::string> d = hwall::sim::rigWorldDifferences(base(), variant);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0], "random_link_mass_error: 0 -> 0.05");
  EXPECT_TRUE(hwall::sim::rigWorldDifferences(base(), base()).empty());
}

TEST(RigWorldYaml, BadFilesAreRefusedWithFileLineFieldAndRange) {
  std::string e = errorOf("time_step_s: 0.5\n");
  EXPECT_NE(e.find("test.yaml:1"), std::string::npos) << e;
  EXPECT_NE(e.find("time_step_s"), std::string::npos) << e;
  EXPECT_NE(e.find("(0, 0.01]"), std::string::npos) << e;
  e = errorOf("seed: 1\njoint_damping: [1, 2]\n");
  EXPECT_NE(e.find("test.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'joint_damping'"), std::string::npos) << e;
  e = errorOf("torque_sensor: {noise_sigma: 0.1}\n");
  EXPECT_NE(e.find("unknown key 'torque_sensor/noise_sigma'"), std::string::npos) << e;
  e = errorOf("q0_rad: [1, 2, 3]\n");
  EXPECT_NE(e.find("7 numbers"), std::string::npos) << e;
  e = errorOf("joint_coulomb_friction_Nm: [0, 0, 0, -1, 0, 0, 0]\n");
  EXPECT_NE(e.find(">= 0"), std::string::npos) << e;
  e = errorOf("self_collision: maybe\n");
  EXPECT_NE(e.find("true or false"), std::string::npos) << e;
  e = errorOf("link_mass_scale: {iiwa_link_4: 0}\n");
  EXPECT_NE(e.find("> 0"), std::string::npos) << e;
  e = errorOf("- a list\n");
  EXPECT_NE(e.find("mapping"), std::string::npos) << e;
  EXPECT_THROW(hwall::sim::loadRigWorldConfigFile("/no/such/sim.yaml", base()), RigConfigFileError);
  // The sim node's own parameters are not rig fields but belong in the file.
  EXPECT_EQ(errorOf("real_time_factor: 0\ncamera: {rate_hz: 30}\ntf_period_s: 0.01\n"), "");
}

}  // namespace
