// A node's own numeric parameters with their documented valid ranges, enforced at start:
// each bad one is reported by name with its range and a hint, and the node refuses to start
// (an out-of-range rate or timeout would otherwise run with a silently wrong behaviour).
#pragma once

#include <ros/node_handle.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace hwall::nodes {

struct RangeCheck {
  const char* name;  // key under the node's ~ namespace
  double min;        // inclusive
  double max;        // inclusive
  const char* unit;
  const char* hint;  // what a good value is and why
};

// Reads ~<check.name> into `value` if set (else keeps the default); appends one line to
// `errors` if it is not a number or lies outside [min, max] (NaN included).
inline void readInRange(const ros::NodeHandle& pnh, const RangeCheck& check, double& value, std::string& errors) {
  if (pnh.hasParam(check.name)) {
    double read = 0.0;
    if (!pnh.getParam(check.name, read)) {
      errors += std::string("  ~") + check.name + " must be a number in " + check.unit + "\n";
      return;
    }
    value = read;
  }
  if (!(value >= check.min && value <= check.max)) {
    char line[256];
    std::snprintf(line, sizeof line, "  ~%s = %g %s is outside its valid range %g .. %g %s (%s)\n", check.name, value,
                  check.unit, check.min, check.max, check.unit, check.hint);
    errors += line;
  }
}

}  // namespace hwall::nodes
