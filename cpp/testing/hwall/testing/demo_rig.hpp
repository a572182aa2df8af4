// The rig every simulator benchmark (and the tests of the demo's loop) runs: the demo's, read from launch_ros1/config/sim.yaml
// (the file hwall_sim_node loads in sim.launch and session.launch) by the same field list
// as the node, so the figures describe the rig the demo runs. sim.yaml is the realistic rig
// (issue 11); launch_ros1/config/sim_ideal.yaml is the ideal one (rigid joints, a perfect
// command link), whose figures the benchmarks print beside the realistic ones in the same run
// (idealRigConfig, idealLoopConfig, printIdealRig). A benchmark that needs a
// variant (a mass error, a noiseless sensor) changes the loaded config and prints it with
// printRig(), which names the file and every field that differs from it.
#pragma once

#include <cstdio>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "hwall/control/controller_config.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/controller_config_yaml.hpp"
#include "hwall/sim/rig_world.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace hwall::bench {

inline std::string demoRigConfigPath() { return std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim.yaml"; }
inline std::string idealRigConfigPath() { return std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/sim_ideal.yaml"; }
inline std::string demoControllerConfigPath() {
  return std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/controller.yaml";
}
inline std::string defaultMapPath() { return std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap"; }

// sim.yaml over the defaults, with the shipped URDF (sim.launch's default urdf argument).
inline hwall::sim::RigWorldConfig demoRigConfig() {
  hwall::sim::RigWorldConfig base;
  base.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  return hwall::sim::loadRigWorldConfigFile(demoRigConfigPath(), base);
}

// sim_ideal.yaml over the defaults, with the shipped URDF.
inline hwall::sim::RigWorldConfig idealRigConfig() {
  hwall::sim::RigWorldConfig base;
  base.urdf_path = std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf";
  return hwall::sim::loadRigWorldConfigFile(idealRigConfigPath(), base);
}

// The closed loop on the demo's rig (sim.yaml), the demo's controller (controller.yaml, as
// session.launch loads it for hwall_controller_node) and the shipped map.
inline hwall::sim::ClosedLoopConfig demoLoopConfig() {
  hwall::sim::ClosedLoopConfig config;
  config.rig = demoRigConfig();
  config.controller = hwall::sim::loadControllerConfigFile(demoControllerConfigPath());
  config.map_path = defaultMapPath();
  return config;
}

// The controller's joint stiffness is a fact of the robot, not a tuning: on a rig with rigid
// joints, or one that reports the link position, the controller gets none (it reads the
// position as reported) - the controller one would configure for that robot.
inline void matchControllerToRig(hwall::sim::ClosedLoopConfig& config) {
  if (!config.rig.elastic_joints.enabled || config.rig.elastic_joints.reported_position != "motor")
  {
    config.controller.joint_stiffness_Nm_per_rad.resize(0);
    config.controller.motor_inertia_kg_m2.resize(0);
    config.controller.door_impedance = 0;  // a rigid arm's observer is exact: the admittance door
  }
}

// The same loop on the ideal rig (sim_ideal.yaml).
inline hwall::sim::ClosedLoopConfig idealLoopConfig() {
  hwall::sim::ClosedLoopConfig config = demoLoopConfig();
  config.rig = idealRigConfig();
  matchControllerToRig(config);
  return config;
}

// "# rig (<label>): launch_ros1/config/sim.yaml" and, for a variant, one line per field
// that differs from the file ("# MODIFIED rig field: name: file value -> used value").
inline void printRig(const char* label, const hwall::sim::RigWorldConfig& used) {
  const auto differences = hwall::sim::rigWorldDifferences(demoRigConfig(), used);
  std::printf("# rig (%s): %s%s\n", label, demoRigConfigPath().c_str(),
              differences.empty() ? " (the demo's rig, unchanged)" : " with the changes below (a VARIANT of the demo's rig)");
  for (const std::string& d : differences) std::printf("# MODIFIED rig field (%s): %s\n", label, d.c_str());
}

// printRig's line for a rig that is sim_ideal.yaml or a variant of it.
inline void printIdealRig(const char* label, const hwall::sim::RigWorldConfig& used) {
  const auto differences = hwall::sim::rigWorldDifferences(idealRigConfig(), used);
  std::printf("# rig (%s): %s%s\n", label, idealRigConfigPath().c_str(),
              differences.empty() ? " (the ideal rig, unchanged)" : " with the changes below (a VARIANT of the ideal rig)");
  for (const std::string& d : differences) std::printf("# MODIFIED rig field (%s): %s\n", label, d.c_str());
}

// The benchmarks' --set FIELD=VALUE: each override set on every controller given (the first
// one's value before it is what the line names as controller.yaml's), one line per override:
// "# MODIFIED ControllerConfig<label>: name = used (controller.yaml: before)".
inline void applyControllerOverrides(const std::vector<std::string>& overrides,
                                     std::initializer_list<hwall::control::ControllerConfig*> controllers,
                                     const char* label = "") {
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("--set wants FIELD=VALUE, got '" + o + "'");
    const std::string name = o.substr(0, eq);
    hwall::control::ControllerConfig& first = **controllers.begin();
    const std::string before = hwall::control::controllerConfigFieldText(first, name);
    for (hwall::control::ControllerConfig* c : controllers) hwall::control::setControllerConfigField(*c, name, o.substr(eq + 1));
    std::printf("# MODIFIED ControllerConfig%s: %s = %s (controller.yaml: %s)\n", label, name.c_str(),
                hwall::control::controllerConfigFieldText(first, name).c_str(), before.c_str());
  }
}

}  // namespace hwall::bench
