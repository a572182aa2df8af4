// The parameters under a node's private namespace that it does not know: a misspelt key
// would otherwise keep its default without a word. A key is known when it equals a known
// name or lies below one (link_mass_scale/<link>, camera/<option>).
#pragma once

#include <ros/node_handle.h>

#include <algorithm>
#include <string>
#include <vector>

namespace hwall::nodes {

// The unknown keys (without the namespace); {"?"} if the parameter server cannot list them.
inline std::vector<std::string> unknownPrivateParams(const ros::NodeHandle& pnh, const std::vector<std::string>& known) {
  std::vector<std::string> all;
  if (!pnh.getParamNames(all)) return {"? (the parameter server did not list its parameters)"};
  const std::string prefix = pnh.getNamespace() + "/";
  std::vector<std::string> unknown;
  for (const std::string& name : all) {
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string key = name.substr(prefix.size());
    const bool is_known = std::any_of(known.begin(), known.end(), [&](const std::string& k) {
      return key == k || key.compare(0, k.size() + 1, k + "/") == 0;
    });
    if (!is_known) unknown.push_back(key);
  }
  return unknown;
}

}  // namespace hwall::nodes
