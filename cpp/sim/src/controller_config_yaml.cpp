#include "hwall/sim/controller_config_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace hwall::sim {
namespace {

int lineOf(const YAML::Node& node) { return node.Mark().is_null() ? 0 : node.Mark().line + 1; }

// The text setControllerConfigField reads: the scalar as written, a list comma-joined.
std::string fieldText(const YAML::Node& node, const std::string& source, const std::string& name) {
  if (node.IsScalar()) return node.Scalar();
  if (node.IsSequence()) {
    std::string text;
    for (const YAML::Node& item : node) {
      if (!item.IsScalar()) {
        throw RigConfigFileError(source, lineOf(item), "'" + name + "' must be a list of numbers");
      }
      text += (text.empty() ? "" : ",") + item.Scalar();
    }
    return text;
  }
  throw RigConfigFileError(source, lineOf(node), "'" + name + "' must be a value or a list, not a mapping");
}

// Sets every leaf of `map` (prefix: the dotted name of the mapping that holds it).
void readMapping(const YAML::Node& map, const std::string& prefix, const std::string& source,
                 const std::vector<std::string>& other_keys, hwall::control::ControllerConfig& config) {
  for (const auto& entry : map) {
    const std::string name = prefix + entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    if (prefix.empty() && std::find(other_keys.begin(), other_keys.end(), name) != other_keys.end()) continue;
    if (value.IsMap()) {
      readMapping(value, name + ".", source, other_keys, config);
      continue;
    }
    try {
      hwall::control::setControllerConfigField(config, name, fieldText(value, source, name));
    } catch (const std::invalid_argument& e) {
      throw RigConfigFileError(source, lineOf(entry.first),
                               std::string(e.what()) + " (fix the key or its value in the controller's YAML file)");
    }
  }
}

}  // namespace

hwall::control::ControllerConfig parseControllerConfig(const std::string& yaml_text, const std::string& source,
                                                       const hwall::control::ControllerConfig& base,
                                                       const std::vector<std::string>& other_keys) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw RigConfigFileError(source, e.mark.is_null() ? 0 : e.mark.line + 1, "not valid YAML: " + e.msg);
  }
  hwall::control::ControllerConfig config = base;
  if (root.IsNull()) return config;
  if (!root.IsMap()) throw RigConfigFileError(source, lineOf(root), "the file must be a mapping of parameter names to values");
  readMapping(root, "", source, other_keys, config);
  return config;
}

hwall::control::ControllerConfig loadControllerConfigFile(const std::string& path,
                                                          const hwall::control::ControllerConfig& base,
                                                          const std::vector<std::string>& other_keys) {
  std::ifstream in(path);
  if (!in) throw RigConfigFileError(path, 0, "cannot read the file (check the path)");
  std::ostringstream text;
  text << in.rdbuf();
  return parseControllerConfig(text.str(), path, base, other_keys);
}

}  // namespace hwall::sim
