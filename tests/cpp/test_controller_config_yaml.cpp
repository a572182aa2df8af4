// The controller's YAML loader of the closed loop (hwall/sim/controller_config_yaml.hpp):
// the demo's controller.yaml reads to the config the node runs, nested keys and lists reach
// their fields, and a bad file is refused with its line and the field.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <type_traits>

#include "hwall/control/controller_config.hpp"
#include "hwall/sim/controller_config_yaml.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::sim::parseControllerConfig;
using hwall::sim::RigConfigFileError;

std::string fieldsText(const ControllerConfig& c) {
  std::string text;
  hwall::control::visitFields(c, [&](const hwall::control::FieldSpec& f, const auto&) {
    text += std::string(f.name) + "=" + hwall::control::controllerConfigFieldText(c, f.name) + "\n";
  });
  return text;
}

TEST(ControllerConfigYaml, TheDemosFileIsTheHeadersDefaults) {
  // controller.yaml lists the defaults (tests/python/test_controller_yaml.py); read through
  // the loader every field must come out as the header's.
  ControllerConfig loaded =
      hwall::sim::loadControllerConfigFile(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/controller.yaml");
  // Except the fields controller.yaml sets for the real, elastic iiwa behind FRI (its
  // comments say so; docs/controller.md, "Elastic joints"): the header's defaults are a rigid
  // robot with an instant command path, which the unit tests' rig is.
  const ControllerConfig rigid;
  EXPECT_EQ(loaded.joint_stiffness_Nm_per_rad.size(), 7);
  EXPECT_EQ(loaded.motor_inertia_kg_m2.size(), 7);
  EXPECT_GT(loaded.loop_delay_s, 0.0);
  loaded.joint_stiffness_Nm_per_rad = rigid.joint_stiffness_Nm_per_rad;
  loaded.motor_inertia_kg_m2 = rigid.motor_inertia_kg_m2;
  loaded.link_rate_filter_s = rigid.link_rate_filter_s;
  loaded.gain_transition_s = rigid.gain_transition_s;
  loaded.loop_delay_s = rigid.loop_delay_s;
  loaded.observer.gain_per_s = rigid.observer.gain_per_s;
  // The onset channel: on in the demo, off in the header (the unit tests' and the golden
  // replay's contact timing stays the main estimate's).
  EXPECT_GT(loaded.observer.onset_gain_per_s, 0.0);
  loaded.observer.onset_gain_per_s = rigid.observer.onset_gain_per_s;
  loaded.path_lead_slow_m = rigid.path_lead_slow_m;
  loaded.path_lead_stop_m = rigid.path_lead_stop_m;
  loaded.door_impedance = rigid.door_impedance;
  // The impedance door's friction compensation and force loop (the elastic iiwa's door only).
  EXPECT_EQ(loaded.door_friction_coulomb_Nm.size(), 7);
  EXPECT_GT(loaded.door_force_gain, 0.0);
  loaded.door_force_gain = rigid.door_force_gain;
  loaded.door_force_limit_N = rigid.door_force_limit_N;
  loaded.door_force_filter_s = rigid.door_force_filter_s;
  loaded.door_friction_coulomb_Nm = rigid.door_friction_coulomb_Nm;
  EXPECT_EQ(fieldsText(loaded), fieldsText(ControllerConfig{}));
}

TEST(ControllerConfigYaml, NestedKeysListsAndWordsReachTheirFields) {
  const ControllerConfig c = parseControllerConfig(
      "hold_stiffness_N_per_m: 12000\n"
      "status_rate_hz: 50\n"  // the node's own: skipped
      "posture_q_rad: [0, 0.5, 0, -1.5, 0, -0.5, 0]\n"
      "observer:\n  gain_per_s: 300\n  g_Base_m_s2: [0, 0, -9.8]\n"
      "motion:\n  path: cartesian\n  speed_mps: 0.5\n",
      "inline");
  EXPECT_EQ(c.hold_stiffness_N_per_m, 12000.0);
  ASSERT_EQ(c.posture_q_rad.size(), 7);
  EXPECT_EQ(c.posture_q_rad[3], -1.5);
  EXPECT_EQ(c.observer.gain_per_s, 300.0);
  EXPECT_EQ(c.observer.g_Base_m_s2.z(), -9.8);
  EXPECT_EQ(c.motion.path, hwall::control::BoardPath::kCartesian);
  EXPECT_EQ(c.motion.speed_mps, 0.5);
  EXPECT_EQ(c.approach_stiffness_N_per_m, ControllerConfig{}.approach_stiffness_N_per_m);  // absent: the base's
}

void expectRefused(const std::string& yaml, int line, const std::string& needle) {
  try {
    parseControllerConfig(yaml, "bad.yaml");
    FAIL() << "accepted: " << yaml;
  } catch (const RigConfigFileError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(ControllerConfigYaml, BadFilesAreRefusedWithLineAndField) {
  expectRefused("tick_s: 0.001\nhold_stiffnes_N_per_m: 1\n", 2, "hold_stiffnes_N_per_m");  // misspelt
  expectRefused("observer:\n  gain: 3\n", 2, "observer.gain");
  expectRefused("hold_stiffness_N_per_m: stiff\n", 1, "hold_stiffness_N_per_m");
  expectRefused("motion:\n  path: zigzag\n", 2, "motion.path");
  expectRefused("posture_q_rad: [[1]]\n", 1, "posture_q_rad");
  expectRefused("[1, 2]\n", 1, "mapping");
  expectRefused("a: [\n", 2, "not valid YAML");
}

TEST(ControllerConfigRanges, UnsafeValuesAreRefusedNamingFieldValueAndRange) {
  // Issue 11: motion/speed_mps 50 and force_limit_N 10^6 (which switched off the ISO/TS
  // 15066 yield) started without complaint.
  ControllerConfig c;
  c.motion.speed_mps = 50.0;
  c.force_limit_N = 1e6;
  c.door_max_stiffness_N_per_m = 4000.0;  // in its own range, but too stiff under the hold stiffness
  const std::string problems = hwall::control::validateControllerConfig(c, 7);
  EXPECT_NE(problems.find("motion.speed_mps must be finite and in (0, 1.4] (got 50)"), std::string::npos) << problems;
  EXPECT_NE(problems.find("force_limit_N must be finite and in (0, 140] (got 1e+06)"), std::string::npos) << problems;
  EXPECT_NE(problems.find("door_max_stiffness_N_per_m must be <= hold_stiffness_N_per_m / 19"), std::string::npos)
      << problems;
  EXPECT_EQ(hwall::control::validateControllerConfig(ControllerConfig{}, 7), "");
}

TEST(ControllerConfigRanges, EveryNumberFieldHasAnUpperBound) {
  std::string unbounded;
  hwall::control::visitFields(ControllerConfig{}, [&](const hwall::control::FieldSpec& f, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (!std::is_same_v<T, hwall::control::BoardPath>)
      if (!std::isfinite(f.range.max)) unbounded += std::string(f.name) + " ";
  });
  EXPECT_EQ(unbounded, "");
}

}  // namespace
