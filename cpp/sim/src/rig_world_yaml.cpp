#include "hwall/sim/rig_world_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <string>
#include <sstream>

#include "hwall/sim/rig_world_fields.hpp"

namespace hwall::sim {
namespace {

int lineOf(const YAML::Node& node) { return node.Mark().is_null() ? 0 : node.Mark().line + 1; }

// The shortest text that reads back as the same double (0.05, not 0.050000000000000003).
std::string number(double v) {
  for (int precision = 6; precision <= 17; ++precision) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    if (precision == 17 || std::stod(s.str()) == v) return s.str();
  }
  return "";
}

std::vector<std::string> split(const std::string& path) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(path);
  while (std::getline(in, part, '/')) parts.push_back(part);
  return parts;
}

// Reads each field of the visitor's list from the YAML mapping.
class YamlReader {
 public:
  YamlReader(const YAML::Node& root, std::string file) : root_(root), file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& problem) const {
    throw RigConfigFileError(file_, lineOf(at), problem);
  }

  // The field's node (null when absent); records the path as known.
  YAML::Node find(const RigField& f) {
    const std::vector<std::string> parts = split(f.name);
    // Node::reset rebinds; `node = child` would assign into the node (yaml-cpp's reference semantics).
    YAML::Node node;
    node.reset(root_);
    std::string prefix;
    for (const std::string& part : parts) {
      known_.insert(prefix + part);
      if (!node.IsMap()) fail(node, "'" + prefix.substr(0, prefix.empty() ? 0 : prefix.size() - 1) +
                                        "' must be a mapping (it holds '" + f.name + "')");
      const YAML::Node child = static_cast<const YAML::Node&>(node)[part];  // const: never inserts
      if (!child) return YAML::Node(YAML::NodeType::Undefined);
      node.reset(child);
      prefix += part + "/";
    }
    return node;
  }

  double toNumber(const RigField& f, const YAML::Node& n) const {
    if (!n.IsScalar()) fail(n, std::string("'") + f.name + "' must be a number (" + f.doc + ")");
    double value = 0.0;
    try {
      value = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, std::string("'") + f.name + "' must be a number, got '" + n.Scalar() + "' (" + f.doc + ")");
    }
    if (!inRange(f, value)) {
      fail(n, std::string("'") + f.name + "' = " + n.Scalar() + " is out of range: it must be finite" +
                  (rangeText(f).empty() ? "" : " and " + rangeText(f)) + " (" + f.doc + ")");
    }
    return value;
  }

  void operator()(const RigField& f, double& value) {
    const YAML::Node n = find(f);
    if (n) value = toNumber(f, n);
  }
  void operator()(const RigField& f, bool& value) {
    const YAML::Node n = find(f);
    if (!n) return;
    try {
      value = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, std::string("'") + f.name + "' must be true or false (" + f.doc + ")");
    }
  }
  void operator()(const RigField& f, std::uint64_t& value) {
    const YAML::Node n = find(f);
    if (!n) return;
    try {
      const long long v = n.as<long long>();
      if (v < 0) throw YAML::Exception(YAML::Mark::null_mark(), "negative");
      value = static_cast<std::uint64_t>(v);
    } catch (const YAML::Exception&) {
      fail(n, std::string("'") + f.name + "' must be an integer >= 0 (" + f.doc + ")");
    }
  }
  void operator()(const RigField& f, std::string& value) {
    const YAML::Node n = find(f);
    if (!n) return;
    if (!n.IsScalar()) fail(n, std::string("'") + f.name + "' must be a string (" + f.doc + ")");
    value = n.Scalar();
  }
  void operator()(const RigField& f, Eigen::VectorXd& value) {
    const YAML::Node n = find(f);
    if (!n) return;
    if (!n.IsSequence() || (n.size() != 0 && n.size() != 7)) {
      fail(n, std::string("'") + f.name + "' must be a list of 7 numbers, one per joint iiwa_joint_1..7, or [] (" +
                  f.doc + ")");
    }
    value.resize(static_cast<Eigen::Index>(n.size()));
    for (std::size_t i = 0; i < n.size(); ++i) value[static_cast<Eigen::Index>(i)] = toNumber(f, n[i]);
  }
  void operator()(const RigField& f, std::map<std::string, double>& value) {
    const YAML::Node n = find(f);
    if (!n) return;
    if (!n.IsMap()) fail(n, std::string("'") + f.name + "' must be a mapping {link name: factor} (" + f.doc + ")");
    value.clear();
    for (const auto& kv : n) value[kv.first.as<std::string>()] = toNumber(f, kv.second);
  }

  // Every key of the file must be a field (or a node key, or a level of a field's path).
  void checkNoUnknown(const YAML::Node& map, const std::string& prefix, const std::set<std::string>& other) const {
    for (const auto& kv : map) {
      const std::string key = prefix + kv.first.as<std::string>();
      if (prefix.empty() && other.count(key)) continue;
      if (!known_.count(key)) {
        std::string names;
        for (const std::string& name : rigWorldFieldNames()) names += (names.empty() ? "" : ", ") + name;
        fail(kv.first, "unknown key '" + key + "': not a rig field (" + names +
                           ") nor one of the sim node's own parameters; check its spelling");
      }
      // A nested level of a field's path (torque_sensor/...): its keys must be fields too.
      const std::vector<std::string> fields = rigWorldFieldNames();
      if (kv.second.IsMap() && std::find(fields.begin(), fields.end(), key) == fields.end()) {
        checkNoUnknown(kv.second, key + "/", other);
      }
    }
  }

 private:
  YAML::Node root_;
  std::string file_;
  std::set<std::string> known_;
};

// Renders a field's value as text.
struct ValueText {
  std::string name;
  std::string out;
  bool found = false;
  void put(const RigField& f, std::string text) {
    if (name == f.name) {
      out = std::move(text);
      found = true;
    }
  }
  void operator()(const RigField& f, const double& v) { put(f, number(v)); }
  void operator()(const RigField& f, const bool& v) { put(f, v ? "true" : "false"); }
  void operator()(const RigField& f, const std::uint64_t& v) { put(f, std::to_string(v)); }
  void operator()(const RigField& f, const std::string& v) { put(f, v); }
  void operator()(const RigField& f, const Eigen::VectorXd& v) {
    std::string s = "[";
    for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + number(v[i]);
    put(f, s + "]");
  }
  void operator()(const RigField& f, const std::map<std::string, double>& v) {
    std::string s = "{";
    for (const auto& [link, factor] : v) s += (s.size() > 1 ? ", " : "") + link + ": " + number(factor);
    put(f, s + "}");
  }
};

}  // namespace

RigConfigFileError::RigConfigFileError(const std::string& file, int line, const std::string& problem)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + problem),
      file_(file),
      line_(line) {}

const std::vector<std::string>& simNodeOwnKeys() {
  static const std::vector<std::string> keys = {"real_time_factor", "camera",         "tf_period_s",
                                                "clock_period_s",   "duration_s",     "lockstep_timeout_s",
                                                "scenario_path",    "session_path",
                                                "publish_user_truth", "user_period_s"};
  return keys;
}

std::string rangeText(const RigField& f) {
  const bool lo = std::isfinite(f.min), hi = std::isfinite(f.max);
  if (lo && hi) return "in " + std::string(f.min_open ? "(" : "[") + number(f.min) + ", " + number(f.max) + (f.max_open ? ")" : "]");
  if (lo) return std::string(f.min_open ? "> " : ">= ") + number(f.min);
  if (hi) return std::string(f.max_open ? "< " : "<= ") + number(f.max);
  return "";
}

namespace {
struct FieldNames {
  std::vector<std::string> names;
  template <class T>
  void operator()(const RigField& f, const T&) { names.emplace_back(f.name); }
};
}  // namespace

std::vector<std::string> rigWorldFieldNames() {
  FieldNames collect;
  const RigWorldConfig config;
  visitRigWorldFields(config, collect);
  return collect.names;
}

RigWorldConfig parseRigWorldConfig(const std::string& yaml_text, const std::string& source, const RigWorldConfig& base,
                                   const std::vector<std::string>& other_keys) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw RigConfigFileError(source, e.mark.line + 1, std::string("not valid YAML: ") + e.msg);
  }
  if (!root.IsMap()) throw RigConfigFileError(source, lineOf(root), "a rig configuration must be a mapping of key: value");
  RigWorldConfig config = base;
  YamlReader reader(root, source);
  visitRigWorldFields(config, reader);
  reader.checkNoUnknown(root, "", std::set<std::string>(other_keys.begin(), other_keys.end()));
  return config;
}

RigWorldConfig loadRigWorldConfigFile(const std::string& path, const RigWorldConfig& base,
                                      const std::vector<std::string>& other_keys) {
  std::ifstream in(path);
  if (!in) throw RigConfigFileError(path, 0, "cannot read the rig configuration file (e.g. launch_ros1/config/sim.yaml)");
  std::ostringstream text;
  text << in.rdbuf();
  return parseRigWorldConfig(text.str(), path, base, other_keys);
}

std::string rigFieldValueText(const RigWorldConfig& config, const std::string& name) {
  ValueText v{name, {}, false};
  visitRigWorldFields(config, v);
  if (!v.found) throw std::invalid_argument("rigFieldValueText: no rig field '" + name + "'");
  return v.out;
}

std::vector<std::string> rigWorldDifferences(const RigWorldConfig& a, const RigWorldConfig& b) {
  std::vector<std::string> out;
  for (const std::string& name : rigWorldFieldNames()) {
    const std::string va = rigFieldValueText(a, name), vb = rigFieldValueText(b, name);
    if (va != vb) out.push_back(name + ": " + va + " -> " + vb);
  }
  return out;
}

}  // namespace hwall::sim
