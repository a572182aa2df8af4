// ControllerConfig from a YAML file: the demo's launch_ros1/config/controller.yaml (which
// hwall_controller_node loads as its ROS parameters) read through the config's one field
// list (hwall/control/controller_config.hpp: setControllerConfigField), so that the closed
// loop of the benchmarks and tests runs the controller the demo runs. Nested mappings are
// the dotted names (`observer: {gain_per_s: 400}` is observer.gain_per_s), lists are vector
// fields; the node's own keys (hwall::control::controllerNodeOwnKeys) are skipped and any
// other unknown key is refused. The file is not validated here: HapticController's
// constructor validates.
#pragma once

#include <string>
#include <vector>

#include "hwall/control/controller_config.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace hwall::sim {

// Every field present in the YAML mapping at `path` set over `base`. Throws
// RigConfigFileError (file, line, the field and the fix) for an unreadable file, a value the
// field cannot take or an unknown key.
hwall::control::ControllerConfig loadControllerConfigFile(
    const std::string& path, const hwall::control::ControllerConfig& base = {},
    const std::vector<std::string>& other_keys = hwall::control::controllerNodeOwnKeys());
// The same from YAML text (`source` names it in errors).
hwall::control::ControllerConfig parseControllerConfig(
    const std::string& yaml_text, const std::string& source, const hwall::control::ControllerConfig& base = {},
    const std::vector<std::string>& other_keys = hwall::control::controllerNodeOwnKeys());

}  // namespace hwall::sim
