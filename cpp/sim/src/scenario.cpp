#include "hwall/sim/scenario.hpp"

#include "yaml_fields.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace hwall::sim {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using detail::lineOf;
using detail::str;
using Fields = detail::YamlFields<ScenarioError>;

void parseBody(const YAML::Node& node, const std::string& file, UserBodyParams& b) {
  Fields f(node, file, "body");
  const std::pair<const char*, double*> entries[] = {
      {"height_m", &b.height_m},           {"shoulder_width_m", &b.shoulder_width_m},
      {"torso_depth_m", &b.torso_depth_m}, {"hip_width_m", &b.hip_width_m},
      {"head_radius_m", &b.head_radius_m}, {"upper_arm_length_m", &b.upper_arm_length_m},
      {"forearm_length_m", &b.forearm_length_m}, {"arm_radius_m", &b.arm_radius_m},
      {"leg_radius_m", &b.leg_radius_m},   {"palm_length_m", &b.palm_length_m},
      {"palm_width_m", &b.palm_width_m},   {"palm_thickness_m", &b.palm_thickness_m},
      {"palm_mass_kg", &b.palm_mass_kg},   {"forearm_mass_kg", &b.forearm_mass_kg},
      {"forearm_wrist_gap_m", &b.forearm_wrist_gap_m}};
  for (const auto& [key, dst] : entries) {
    *dst = f.number(key, *dst);
    f.checkPositive(key, *dst);
  }
  f.checkNoUnknown();
  if (!(b.forearm_wrist_gap_m < 0.8 * b.forearm_length_m)) {
    f.fail(node["forearm_wrist_gap_m"] ? node["forearm_wrist_gap_m"] : node,
           "body: 'forearm_wrist_gap_m' must be below 0.8 of 'forearm_length_m' (the forearm's collision capsule "
           "begins that far from the wrist)");
  }
  if (b.height_m < 1.0 || b.height_m > 2.3) {
    f.fail(node["height_m"] ? node["height_m"] : node, "body: 'height_m' must be within 1.0-2.3 m");
  }
}

void parsePalm(const YAML::Node& node, const std::string& file, PalmDriveParams& p) {
  Fields f(node, file, "palm");
  const std::pair<const char*, double*> entries[] = {
      {"stiffness_N_per_m", &p.stiffness_N_per_m},
      {"damping_Ns_per_m", &p.damping_Ns_per_m},
      {"rot_stiffness_Nm_per_rad", &p.rot_stiffness_Nm_per_rad},
      {"rot_damping_Nms_per_rad", &p.rot_damping_Nms_per_rad},
      {"max_force_N", &p.max_force_N}};
  for (const auto& [key, dst] : entries) {
    *dst = f.number(key, *dst);
    f.checkPositive(key, *dst);
  }
  f.checkNoUnknown();
}

void parseStart(const YAML::Node& node, const std::string& file, UserStartPose& s) {
  Fields f(node, file, "start");
  s.x_m = f.number("x_m", s.x_m);
  s.y_m = f.number("y_m", s.y_m);
  s.yaw_rad = f.number("yaw_deg", s.yaw_rad / kDeg) * kDeg;
  f.checkNoUnknown();
}

struct TimelineState {
  Eigen::Vector2d pelvis_xy;
  bool have_palm_normal = false;  // set by a reach
  Eigen::Vector3d palm_normal = Eigen::Vector3d::UnitX();
};

UserAction parseAction(const YAML::Node& item, const std::string& file, TimelineState& state) {
  if (!item.IsMap() || item.size() != 1) {
    throw ScenarioError(file, lineOf(item),
                        "each action must be a mapping with exactly one key, the action's name "
                        "(e.g. '- reach: {to: [0.8, 0, 1.3], duration_s: 0.7}')");
  }
  const std::string name = item.begin()->first.as<std::string>();
  const YAML::Node body = item.begin()->second;
  static const std::map<std::string, UserAction::Kind> kinds = {
      {"stand", UserAction::Kind::Stand},     {"walk", UserAction::Kind::Walk},
      {"turn", UserAction::Kind::Turn},       {"look", UserAction::Kind::Look},
      {"reach", UserAction::Kind::Reach},     {"push", UserAction::Kind::Push},
      {"hold", UserAction::Kind::Hold},       {"release", UserAction::Kind::Release},
      {"push_door", UserAction::Kind::PushDoor}, {"lower", UserAction::Kind::Lower}};
  const auto it = kinds.find(name);
  if (it == kinds.end()) {
    std::string known;
    for (const auto& kv : kinds) known += (known.empty() ? "" : ", ") + kv.first;
    throw ScenarioError(file, lineOf(item), "unknown action '" + name + "' (known actions: " + known + ")");
  }
  UserAction a;
  a.kind = it->second;
  a.line = lineOf(item);
  Fields f(body.IsNull() ? YAML::Node(YAML::NodeType::Map) : body, file, "action '" + name + "'");
  auto duration = [&](const char* key = "duration_s") {
    const double d = f.number(key);
    f.checkPositive(key, d);
    return d;
  };
  switch (a.kind) {
    case UserAction::Kind::Stand:
    case UserAction::Kind::Hold:
    case UserAction::Kind::Lower:
      a.duration_s = duration();
      break;
    case UserAction::Kind::Walk: {
      a.to_m = f.point("to", 2);
      a.speed_mps = f.number("speed_mps", 1.4);
      f.checkPositive("speed_mps", a.speed_mps);
      if (a.speed_mps > 2.5) f.fail(body["speed_mps"], "action 'walk': 'speed_mps' above 2.5 m/s is running, not walking");
      const double distance = (a.to_m.head<2>() - state.pelvis_xy).norm();
      // Minimum-jerk walk: mean speed = distance / duration; peak = 1.875 * mean.
      a.duration_s = std::max(distance / a.speed_mps, 0.2);
      state.pelvis_xy = a.to_m.head<2>();
      break;
    }
    case UserAction::Kind::Turn:
      a.yaw_rad = f.number("yaw_deg") * kDeg;
      a.duration_s = duration();
      break;
    case UserAction::Kind::Look:
      a.to_m = f.point("at", 3);
      a.duration_s = duration();
      break;
    case UserAction::Kind::Reach: {
      a.to_m = f.point("to", 3);
      a.palm_normal = f.has("palm_normal") ? f.unitVector("palm_normal") : Eigen::Vector3d(-1.0, 0.0, 0.0);
      f.node("palm_normal");
      a.duration_s = duration();
      const bool any = f.flag("allow_any_duration", false);
      if (!any && (a.duration_s < kHumanReachMin_s || a.duration_s > kHumanReachMax_s)) {
        f.fail(body["duration_s"], "action 'reach': duration_s " + str(a.duration_s) +
                                        " s is outside a human reach's 0.4-1.0 s (set 'allow_any_duration: true' "
                                        "to override)");
      }
      state.have_palm_normal = true;
      state.palm_normal = a.palm_normal;
      break;
    }
    case UserAction::Kind::Push: {
      if (f.has("direction")) {
        a.direction = f.unitVector("direction");
      } else if (state.have_palm_normal) {
        a.direction = state.palm_normal;
      } else {
        f.fail(body, "action 'push': no 'direction' and no earlier reach whose palm_normal it could use");
      }
      a.max_travel_m = f.number("max_travel_m", a.max_travel_m);
      f.checkPositive("max_travel_m", a.max_travel_m);
      const YAML::Node force = f.node("force_N");
      if (!force) f.fail(body, "action 'push': missing field 'force_N' (a number, or a profile [[t_s, N], ...])");
      if (force.IsSequence()) {
        if (f.has("duration_s")) f.fail(body["duration_s"], "action 'push': give either a force profile or duration_s, not both (the profile's last time is the duration)");
        double last_t = -1.0;
        for (const YAML::Node& point : force) {
          const Eigen::Vector3d tp = f.toVector(point, "force_N", 2, 0.0);
          if (point.size() != 2) f.fail(point, "action 'push': each force_N point must be [t_s, N]");
          if (tp.x() < 0.0) f.fail(point, "action 'push': force profile time must be >= 0 (got " + str(tp.x()) + ")");
          if (tp.x() <= last_t) f.fail(point, "action 'push': force profile times must increase");
          if (tp.y() < 0.0) f.fail(point, "action 'push': force must be >= 0 N (a hand pushes, it does not pull)");
          last_t = tp.x();
          a.force_profile.emplace_back(tp.x(), tp.y());
        }
        if (a.force_profile.size() < 2) f.fail(force, "action 'push': a force profile needs at least 2 points");
        a.duration_s = a.force_profile.back().x();
        if (!(a.duration_s > 0.0)) f.fail(force, "action 'push': the force profile must last > 0 s");
      } else {
        const double force_N = f.toNumber(force, "force_N");
        if (force_N < 0.0) f.fail(force, "action 'push': force must be >= 0 N (a hand pushes, it does not pull)");
        a.duration_s = duration();
        // A step of force would ring the palm against the board: ramp up over 0.2 s (or less).
        const double ramp_s = std::min(f.number("ramp_s", 0.2), a.duration_s);
        f.checkNonNegative("ramp_s", ramp_s);
        a.force_profile = {{0.0, 0.0}, {ramp_s, force_N}, {a.duration_s, force_N}};
        if (ramp_s == 0.0) a.force_profile.erase(a.force_profile.begin());
        if (ramp_s == a.duration_s) a.force_profile.pop_back();
      }
      f.node("ramp_s");
      f.node("duration_s");
      a.force_N = a.force_profile.back().y();
      break;
    }
    case UserAction::Kind::Release:
      a.duration_s = duration();
      a.distance_m = f.number("distance_m", a.distance_m);
      f.checkNonNegative("distance_m", a.distance_m);
      a.direction = state.palm_normal;
      break;
    case UserAction::Kind::PushDoor: {
      a.hinge_m = f.point("hinge", 2);
      a.sweep_rad = f.number("sweep_deg") * kDeg;
      if (std::abs(a.sweep_rad) > 120.0 * kDeg) f.fail(body["sweep_deg"], "action 'push_door': |sweep_deg| must be <= 120");
      a.force_N = f.number("force_N");
      f.checkNonNegative("force_N", a.force_N);
      a.duration_s = duration();
      break;
    }
  }
  f.checkNoUnknown();
  return a;
}

Scenario parseNode(const YAML::Node& root, const std::string& file) {
  Scenario s;
  s.name = file;
  if (!root.IsMap()) throw ScenarioError(file, lineOf(root), "the file must be a mapping with an 'actions' list");
  Fields top(root, file, "scenario");
  if (const YAML::Node n = top.node("body")) parseBody(n, file, s.body);
  if (const YAML::Node n = top.node("palm")) parsePalm(n, file, s.palm);
  if (const YAML::Node n = top.node("start")) parseStart(n, file, s.start);
  top.node("name");
  if (root["name"]) s.name = root["name"].as<std::string>();
  const YAML::Node actions = top.node("actions");
  if (!actions) throw ScenarioError(file, lineOf(root), "missing 'actions' (a list of actions, e.g. '- stand: {duration_s: 1}')");
  if (!actions.IsSequence() || actions.size() == 0) {
    throw ScenarioError(file, lineOf(actions), "'actions' must be a non-empty list");
  }
  top.checkNoUnknown();
  TimelineState state;
  state.pelvis_xy = Eigen::Vector2d(s.start.x_m, s.start.y_m);
  double t = 0.0;
  for (const YAML::Node& item : actions) {
    UserAction a = parseAction(item, file, state);
    a.start_s = t;
    t += a.duration_s;
    s.actions.push_back(std::move(a));
  }
  return s;
}

}  // namespace

const char* toString(UserAction::Kind kind) {
  switch (kind) {
    case UserAction::Kind::Stand: return "stand";
    case UserAction::Kind::Walk: return "walk";
    case UserAction::Kind::Turn: return "turn";
    case UserAction::Kind::Look: return "look";
    case UserAction::Kind::Reach: return "reach";
    case UserAction::Kind::Push: return "push";
    case UserAction::Kind::Hold: return "hold";
    case UserAction::Kind::Release: return "release";
    case UserAction::Kind::PushDoor: return "push_door";
    case UserAction::Kind::Lower: return "lower";
  }
  return "?";
}

ScenarioError::ScenarioError(const std::string& file, int line, const std::string& problem)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + problem), file_(file), line_(line) {}

Scenario parseScenarioString(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(source_name, e.mark.line + 1, "not valid YAML: " + e.msg);
  }
  try {
    return parseNode(root, source_name);
  } catch (const ScenarioError&) {
    throw;
  } catch (const YAML::Exception& e) {
    throw ScenarioError(source_name, e.mark.is_null() ? 0 : e.mark.line + 1, std::string("malformed scenario: ") + e.msg);
  }
}

Scenario parseScenarioFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ScenarioError(path, 0, "cannot open the scenario file (does it exist? examples: scenarios/*.yaml)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parseScenarioString(buffer.str(), path);
}

}  // namespace hwall::sim
