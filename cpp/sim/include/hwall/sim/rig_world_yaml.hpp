// RigWorldConfig from a YAML file: the demo's launch_ros1/config/sim.yaml (which
// hwall_sim_node loads as its ROS parameters) read by the same field list
// (rig_world_fields.hpp), so that a benchmark or a test runs the rig the demo runs. Variants
// (a mass error, another sensor) are made in code on the loaded config and reported with
// rigWorldDifferences(), so a figure always says which rig it describes.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "hwall/sim/rig_world.hpp"

namespace hwall::sim {

// A problem of a rig configuration file, with the file and line (0: unknown) in what().
class RigConfigFileError : public std::runtime_error {
 public:
  RigConfigFileError(const std::string& file, int line, const std::string& problem);
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

// The sim node's parameters in sim.yaml that are not the rig's (camera, pacing, /tf): a rig
// file may carry them; any other unknown key is an error (a misspelt field is not ignored).
const std::vector<std::string>& simNodeOwnKeys();

// Reads every RigWorldConfig field present in the YAML mapping at `path` over `base` (absent
// fields keep base's values; base normally carries urdf_path, which sim.yaml leaves to the
// launch file). Throws RigConfigFileError naming the file, line, field and the fix for an
// unreadable file, a wrong type, a value out of range or an unknown key.
RigWorldConfig loadRigWorldConfigFile(const std::string& path, const RigWorldConfig& base,
                                      const std::vector<std::string>& other_keys = simNodeOwnKeys());
// The same from YAML text (`source` names it in errors).
RigWorldConfig parseRigWorldConfig(const std::string& yaml_text, const std::string& source, const RigWorldConfig& base,
                                   const std::vector<std::string>& other_keys = simNodeOwnKeys());

// One line per field whose value differs, "name: <a's value> -> <b's value>" (empty: same
// rig), in the field list's order.
std::vector<std::string> rigWorldDifferences(const RigWorldConfig& a, const RigWorldConfig& b);
// A field's value as text ("[0.5, 0.5, ...]", "{iiwa_link_4: 1.1}", "true", "0.001").
std::string rigFieldValueText(const RigWorldConfig& config, const std::string& name);

}  // namespace hwall::sim
