// Private to hwall_sim: reading one YAML mapping of a scenario or session file with errors
// that name the file, the line, the field and the fix. It remembers the keys read, so that a
// misspelt key is reported instead of silently ignored. `Error` is the file kind's exception
// type, constructed as Error(file, line, problem).
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>

#include <cmath>
#include <set>
#include <sstream>
#include <string>
#include <utility>

namespace hwall::sim::detail {

inline int lineOf(const YAML::Node& node) { return node.Mark().is_null() ? 0 : node.Mark().line + 1; }

inline std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

template <class Error>
class YamlFields {
 public:
  YamlFields(const YAML::Node& map, std::string file, std::string what)
      : map_(map), file_(std::move(file)), what_(std::move(what)) {
    if (!map_.IsMap()) fail(map_, what_ + " must be a mapping of key: value");
  }

  [[noreturn]] void fail(const YAML::Node& at, const std::string& problem) const {
    throw Error(file_, lineOf(at), problem);
  }
  const YAML::Node& map() const { return map_; }
  bool has(const std::string& key) const { return static_cast<bool>(map_[key]); }
  // The key's node (null if absent), marked as read.
  YAML::Node node(const std::string& key) {
    used_.insert(key);
    return map_[key];
  }
  // Where to point an error about `key`: its node, else the mapping.
  YAML::Node at(const std::string& key) const { return map_[key] ? map_[key] : map_; }

  double number(const std::string& key) {
    const YAML::Node n = node(key);
    if (!n) fail(map_, what_ + ": missing field '" + key + "'");
    return toNumber(n, key);
  }
  double number(const std::string& key, double fallback) { return has(key) ? number(key) : (node(key), fallback); }
  double positive(const std::string& key) {
    const double v = number(key);
    checkPositive(key, v);
    return v;
  }
  double positive(const std::string& key, double fallback) { return has(key) ? positive(key) : (node(key), fallback); }
  double nonNegative(const std::string& key, double fallback) {
    const double v = number(key, fallback);
    checkNonNegative(key, v);
    return v;
  }
  void checkPositive(const std::string& key, double value) const {
    if (!(value > 0.0)) fail(at(key), what_ + ": '" + key + "' must be > 0 (got " + str(value) + ")");
  }
  void checkNonNegative(const std::string& key, double value) const {
    if (value < 0.0) fail(at(key), what_ + ": '" + key + "' must be >= 0 (got " + str(value) + ")");
  }
  bool flag(const std::string& key, bool fallback) {
    const YAML::Node n = node(key);
    if (!n) return fallback;
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, what_ + ": '" + key + "' must be true or false");
    }
  }
  std::string text(const std::string& key) {
    const YAML::Node n = node(key);
    if (!n) fail(map_, what_ + ": missing field '" + key + "'");
    if (!n.IsScalar()) fail(n, what_ + ": '" + key + "' must be a string");
    return n.Scalar();
  }
  // A list of min_size..3 numbers (min_size 2 or 3); a 2-list gets z = fallback_z.
  Eigen::Vector3d point(const std::string& key, int min_size, double fallback_z = 0.0) {
    const YAML::Node n = node(key);
    if (!n) fail(map_, what_ + ": missing field '" + key + "'");
    return toVector(n, key, min_size, fallback_z);
  }
  // The same for a list node that is not a field of this mapping (`key` names it in errors).
  Eigen::Vector3d toVector(const YAML::Node& n, const std::string& key, int min_size, double fallback_z) const {
    if (!n.IsSequence() || static_cast<int>(n.size()) < min_size || n.size() > 3) {
      fail(n, what_ + ": '" + key + "' must be a list of " + (min_size == 3 ? "3" : "2 or 3") + " numbers [x, y" +
                  (min_size == 3 ? ", z]" : "(, z)]"));
    }
    Eigen::Vector3d v(0.0, 0.0, fallback_z);
    for (std::size_t i = 0; i < n.size(); ++i) v[static_cast<int>(i)] = toNumber(n[i], key);
    return v;
  }
  Eigen::Vector3d unitVector(const std::string& key) {
    const Eigen::Vector3d v = point(key, 3);
    if (v.norm() < 1e-9) fail(map_[key], what_ + ": '" + key + "' must not be the zero vector");
    return v.normalized();
  }
  // Exactly `size` numbers (2 or 3), or 2 to 3 when size is 0; `shape` says what is expected.
  Eigen::Vector3d list(const std::string& key, int size, const char* shape) {
    const YAML::Node n = node(key);
    if (!n) fail(map_, what_ + ": missing field '" + key + "' (" + shape + ")");
    const int got = n.IsSequence() ? static_cast<int>(n.size()) : -1;
    if (size > 0 ? got != size : (got < 2 || got > 3)) fail(n, what_ + ": '" + key + "' must be " + shape);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (int i = 0; i < got; ++i) v[i] = toNumber(n[static_cast<std::size_t>(i)], key);
    return v;
  }
  // Every key of the mapping must have been read.
  void checkNoUnknown() const {
    for (const auto& kv : map_) {
      const std::string key = kv.first.as<std::string>();
      if (!used_.count(key)) {
        std::string known;
        for (const std::string& k : used_) known += (known.empty() ? "" : ", ") + k;
        fail(kv.first, what_ + ": unknown field '" + key + "' (known: " + known + ")");
      }
    }
  }
  double toNumber(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, what_ + ": '" + key + "' must be a number");
    double value = 0.0;
    try {
      value = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, what_ + ": '" + key + "' must be a number (got '" + n.Scalar() + "')");
    }
    if (!std::isfinite(value)) fail(n, what_ + ": '" + key + "' must be a finite number (got '" + n.Scalar() + "')");
    return value;
  }

 private:
  YAML::Node map_;
  std::string file_;
  std::string what_;
  std::set<std::string> used_;
};

}  // namespace hwall::sim::detail
