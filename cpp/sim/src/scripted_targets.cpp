#include "hwall/sim/scripted_targets.hpp"

#include "yaml_fields.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "hwall/geometry/angles.hpp"

namespace hwall::sim {

namespace {

constexpr double kDeg = geometry::kPi / 180.0;
// A hinge farther than this from the door's plane is a typo, not a design.
constexpr double kHingeOnPlaneTolerance_m = 0.01;

using detail::lineOf;
using detail::str;
using Fields = detail::YamlFields<SessionError>;

void parsePrediction(const YAML::Node& node, const std::string& file, PredictionParams& p) {
  Fields f(node, file, "prediction");
  p.min_approach_speed_mps = f.positive("min_approach_speed_mps", p.min_approach_speed_mps);
  p.max_lookahead_s = f.positive("max_lookahead_s", p.max_lookahead_s);
  p.max_gaze_distance_m = f.positive("max_gaze_distance_m", p.max_gaze_distance_m);
  p.gaze_agreement_m = f.nonNegative("gaze_agreement_m", p.gaze_agreement_m);
  p.aim_margin_m = f.nonNegative("aim_margin_m", p.aim_margin_m);
  p.deadband_m = f.nonNegative("deadband_m", p.deadband_m);
  p.latch_distance_m = f.positive("latch_distance_m", p.latch_distance_m);
  p.unlatch_distance_m = f.positive("unlatch_distance_m", p.unlatch_distance_m);
  p.leaf_margin_m = f.positive("leaf_margin_m", p.leaf_margin_m);
  f.checkNoUnknown();
  if (!(p.unlatch_distance_m > p.latch_distance_m)) {
    f.fail(f.at("unlatch_distance_m"), "prediction: 'unlatch_distance_m' (" + str(p.unlatch_distance_m) +
                                           ") must be larger than 'latch_distance_m' (" + str(p.latch_distance_m) +
                                           "), or the latch would chatter");
  }
}

SessionTarget parseTarget(const YAML::Node& node, const std::string& file, const Eigen::Vector3d& p_WorldBase_m,
                          const PredictionParams& prediction) {
  SessionTarget t;
  t.line = lineOf(node);
  Fields f(node, file, "target");
  const double id = f.number("id");
  if (!(id >= 1.0 && id <= 4294967295.0 && id == std::floor(id))) {
    f.fail(f.at("id"), "target: 'id' must be a whole number >= 1 (0 means 'no target' on /hwall/target)");
  }
  t.id = static_cast<std::uint32_t>(id);
  const std::string what = "target " + std::to_string(t.id);
  const std::string kind = f.text("kind");
  if (kind == "wall") {
    t.kind = SessionTarget::Kind::kWall;
  } else if (kind == "door") {
    t.kind = SessionTarget::Kind::kDoor;
  } else {
    f.fail(f.at("kind"), what + ": unknown kind '" + kind + "' (known: wall, door)");
  }

  const YAML::Node actions = f.node("actions");
  if (!actions || !actions.IsSequence() || actions.size() == 0) {
    f.fail(actions ? actions : node, what + ": 'actions' must be a non-empty list of the scenario's action indices "
                                            "(0-based) during which the target is active, e.g. [2, 3, 4]");
  }
  for (const YAML::Node& a : actions) {
    const double index = f.toNumber(a, "actions");
    if (!(index >= 0.0 && index == std::floor(index) && index < 1e6)) {
      f.fail(a, what + ": 'actions' holds scenario action indices, whole numbers >= 0 (got " + str(index) + ")");
    }
    t.actions.push_back(static_cast<int>(index));
  }

  t.yaw_rad = f.number("yaw_deg") * kDeg;
  const Eigen::Vector3d n(std::cos(t.yaw_rad), std::sin(t.yaw_rad), 0.0);
  const Eigen::Vector3d tangent(-std::sin(t.yaw_rad), std::cos(t.yaw_rad), 0.0);
  const bool has_point = f.has("point_m");
  Eigen::Vector3d p_BasePoint = Eigen::Vector3d::Zero();
  if (has_point) p_BasePoint = f.list("point_m", 3, "a list of 3 numbers [x, y, z], world frame, m") - p_WorldBase_m;
  if (f.has("d_m")) {
    if (has_point) f.fail(f.at("d_m"), what + ": give the plane either by 'point_m' or by 'd_m', not both");
    t.d_m = f.number("d_m");
  } else if (has_point) {
    t.d_m = n.dot(p_BasePoint);
  } else {
    f.fail(node, what + ": missing the wall plane: give 'point_m' (a point on it, world frame) or 'd_m' "
                        "(its distance n . p in the base frame)");
  }

  if (f.has("height_range_m")) {
    const Eigen::Vector3d z = f.list("height_range_m", 2, "a list [z_bottom, z_top] of world heights, m");
    if (!(z.y() > z.x())) f.fail(f.at("height_range_m"), what + ": 'height_range_m' must be [bottom, top] with top > bottom");
    t.z_min_m = z.x() - p_WorldBase_m.z();
    t.z_max_m = z.y() - p_WorldBase_m.z();
  }

  if (t.kind == SessionTarget::Kind::kWall) {
    if (f.has("width_m")) {
      if (!has_point) f.fail(f.at("width_m"), what + ": 'width_m' is centred on 'point_m': give 'point_m' too");
      const double width = f.positive("width_m");
      const double s_centre = tangent.dot(p_BasePoint);
      t.s_min_m = s_centre - 0.5 * width;
      t.s_max_m = s_centre + 0.5 * width;
    }
    for (const char* door_only : {"hinge_m", "stiffness_N_per_m", "damping_Ns_per_m"}) {
      if (f.has(door_only)) f.fail(f.at(door_only), what + ": '" + door_only + "' is for doors (kind: door)");
    }
  } else {
    if (!has_point) {
      f.fail(node, what + ": a door needs 'point_m', a point on its closed leaf (world frame): the leaf runs "
                          "from the hinge through it");
    }
    Eigen::Vector3d hinge = f.list("hinge_m", 0, "a list [x, y] (or [x, y, z]) of the vertical hinge axis, world frame, m");
    hinge.z() = 0.0;  // a vertical axis: only x, y matter
    t.p_BaseHinge_m = hinge - Eigen::Vector3d(p_WorldBase_m.x(), p_WorldBase_m.y(), 0.0);
    const double off_plane_m = n.dot(t.p_BaseHinge_m) - t.d_m;
    if (std::abs(off_plane_m) > kHingeOnPlaneTolerance_m) {
      f.fail(f.at("hinge_m"), what + ": the hinge is " + str(off_plane_m) +
                                  " m off the door's closed plane (n . p = d); put it on the plane through point_m");
    }
    t.door_width_m = f.positive("width_m");
    if (!(t.door_width_m > 2.0 * prediction.leaf_margin_m + 0.01)) {
      f.fail(f.at("width_m"), what + ": 'width_m' " + str(t.door_width_m) + " m leaves no room for a contact " +
                                  str(prediction.leaf_margin_m) + " m inside both ends of the leaf (make it wider "
                                  "or lower prediction.leaf_margin_m)");
    }
    t.door_stiffness_N_per_m = f.positive("stiffness_N_per_m");
    t.door_damping_Ns_per_m = f.positive("damping_Ns_per_m");
    const double s_hinge = tangent.dot(t.p_BaseHinge_m);
    const double side = tangent.dot(p_BasePoint) - s_hinge;
    if (std::abs(side) < 1e-3) f.fail(f.at("point_m"), what + ": 'point_m' is on the hinge: put it on the leaf");
    if (side > 0.0) {
      t.s_min_m = s_hinge + prediction.leaf_margin_m;
      t.s_max_m = s_hinge + t.door_width_m - prediction.leaf_margin_m;
    } else {
      t.s_min_m = s_hinge - t.door_width_m + prediction.leaf_margin_m;
      t.s_max_m = s_hinge - prediction.leaf_margin_m;
    }
  }
  f.checkNoUnknown();
  return t;
}

Session parseRoot(const YAML::Node& root, const std::string& file, const std::string& base_dir,
                  bool check_scenario_exists) {
  Session s;
  s.file = file;
  s.name = file;
  if (!root.IsMap()) throw SessionError(file, lineOf(root), "the file must be a mapping with 'scenario' and 'targets'");
  Fields top(root, file, "session");
  if (top.has("name")) s.name = top.text("name");
  // The session file is the one place that names the scenario: the simulator and the target
  // source both read it from here (session.launch passes only the session).
  if (!top.has("scenario")) {
    throw SessionError(file, lineOf(root), "missing 'scenario': name the simulated user's script, relative to this "
                                           "file (e.g. 'scenario: ../scenarios/session_demo.yaml' or "
                                           "'scenario: my_scenario.yaml' beside it)");
  }
  const YAML::Node scenario = top.node("scenario");
  if (!scenario.IsScalar() || scenario.Scalar().empty()) {
    throw SessionError(file, lineOf(scenario), "'scenario' must be the path of a scenario file (scenarios/*.yaml), "
                                               "relative to this file or absolute");
  }
  s.scenario_path = scenario.Scalar();
  if (!base_dir.empty() && std::filesystem::path(s.scenario_path).is_relative()) {
    s.scenario_path = (std::filesystem::path(base_dir) / s.scenario_path).lexically_normal().string();
  }
  if (check_scenario_exists) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(s.scenario_path, ec)) {
      throw SessionError(file, lineOf(scenario), "scenario '" + scenario.Scalar() + "' (" + s.scenario_path +
                                                     ") is not a file; give the scenario's path relative to this "
                                                     "session file (or absolute)");
    }
  }
  if (top.has("base_in_world_m")) s.p_WorldBase_m = top.list("base_in_world_m", 3, "a list of 3 numbers [x, y, z], m");
  s.end_margin_s = top.number("end_margin_s", s.end_margin_s);
  if (s.end_margin_s < 0.0) top.fail(top.at("end_margin_s"), "session: 'end_margin_s' must be >= 0 s");
  if (const YAML::Node p = top.node("prediction")) parsePrediction(p, file, s.prediction);
  const YAML::Node targets = top.node("targets");
  if (!targets) {
    throw SessionError(file, lineOf(root), "missing 'targets' (a list of walls and doors, e.g. '- {id: 1, kind: wall, "
                                           "actions: [2, 3], yaw_deg: 0, point_m: [0.85, 0, 1.25]}')");
  }
  if (!targets.IsSequence()) throw SessionError(file, lineOf(targets), "'targets' must be a list");
  top.checkNoUnknown();
  std::set<std::uint32_t> ids;
  for (const YAML::Node& item : targets) {
    SessionTarget t = parseTarget(item, file, s.p_WorldBase_m, s.prediction);
    if (!ids.insert(t.id).second) {
      throw SessionError(file, t.line, "target id " + std::to_string(t.id) + " is used twice (ids must be unique)");
    }
    s.targets.push_back(std::move(t));
  }
  return s;
}

// Keeps a value inside [lo, hi] (both may be infinite).
double clampTo(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

}  // namespace

SessionError::SessionError(const std::string& file, int line, const std::string& problem)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + problem) {}

namespace {

Session parseSessionText(const std::string& yaml_text, const std::string& source_name, const std::string& base_dir,
                         bool check_scenario_exists) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw SessionError(source_name, e.mark.line + 1, "not valid YAML: " + e.msg);
  }
  try {
    return parseRoot(root, source_name, base_dir, check_scenario_exists);
  } catch (const SessionError&) {
    throw;
  } catch (const YAML::Exception& e) {
    throw SessionError(source_name, e.mark.is_null() ? 0 : e.mark.line + 1, std::string("malformed session: ") + e.msg);
  }
}

}  // namespace

Session parseSessionString(const std::string& yaml_text, const std::string& source_name, const std::string& base_dir) {
  return parseSessionText(yaml_text, source_name, base_dir, false);
}

Session parseSessionFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SessionError(path, 0, "cannot open the session file (does it exist? examples: sessions/*.yaml)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  // An empty parent (a file in the working directory) resolves against ".".
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return parseSessionText(buffer.str(), path, dir, true);
}

ContactPrediction predictContactPoint(const SessionTarget& target, const PredictionParams& params,
                                      const UserObservation& user) {
  const Eigen::Vector3d n(std::cos(target.yaw_rad), std::sin(target.yaw_rad), 0.0);
  const Eigen::Vector3d tangent(-std::sin(target.yaw_rad), std::cos(target.yaw_rad), 0.0);
  // A point of the plane is on the wall when its (s, z) lies within the extent (+ margin).
  const auto aimsAtWall = [&](const Eigen::Vector3d& p_BaseOnPlane) {
    const double s_m = tangent.dot(p_BaseOnPlane);
    const double m = params.aim_margin_m;
    return s_m >= target.s_min_m - m && s_m <= target.s_max_m + m && p_BaseOnPlane.z() >= target.z_min_m - m &&
           p_BaseOnPlane.z() <= target.z_max_m + m;
  };
  ContactPrediction out;
  const double distance_m = n.dot(user.p_BasePalm_m) - target.d_m;  // > 0: in front (the user's side)
  const double approach_mps = -n.dot(user.v_BasePalm_mps);
  // The gaze ray meets the plane at head + lambda * gaze, lambda = head distance / -(n . gaze).
  const double head_distance_m = n.dot(user.p_BaseHead_m) - target.d_m;
  const double gaze_toward = -n.dot(user.gaze_Base);
  Eigen::Vector3d p_BaseOnPlane = user.p_BasePalm_m - distance_m * n;  // the projection
  Eigen::Vector3d p_BasePalmHit = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BaseGazeHit = Eigen::Vector3d::Zero();
  bool palm_aims = false;
  bool gaze_aims = false;
  if (distance_m > 0.0 && approach_mps > params.min_approach_speed_mps &&
      distance_m < approach_mps * params.max_lookahead_s) {
    p_BasePalmHit = user.p_BasePalm_m + (distance_m / approach_mps) * user.v_BasePalm_mps;
    palm_aims = aimsAtWall(p_BasePalmHit);
  }
  if (head_distance_m > 0.0 && gaze_toward > 0.0 && head_distance_m < gaze_toward * params.max_gaze_distance_m) {
    p_BaseGazeHit = user.p_BaseHead_m + (head_distance_m / gaze_toward) * user.gaze_Base;
    gaze_aims = aimsAtWall(p_BaseGazeHit);
  }
  if (gaze_aims && !(palm_aims && (p_BasePalmHit - p_BaseGazeHit).norm() > params.gaze_agreement_m)) {
    p_BaseOnPlane = p_BaseGazeHit;
    out.from = ContactPrediction::From::kGaze;
  } else if (palm_aims) {
    p_BaseOnPlane = p_BasePalmHit;
    out.from = ContactPrediction::From::kPalm;
  }
  const double s_m = clampTo(tangent.dot(p_BaseOnPlane), target.s_min_m, target.s_max_m);
  const double z_m = clampTo(p_BaseOnPlane.z(), target.z_min_m, target.z_max_m);
  out.p_BaseContact_m = target.d_m * n + s_m * tangent + z_m * Eigen::Vector3d::UnitZ();
  return out;
}

ScriptedTargetSource::ScriptedTargetSource(Session session, const Scenario& scenario) : session_(std::move(session)) {
  const int action_count = static_cast<int>(scenario.actions.size());
  target_of_action_.assign(scenario.actions.size(), -1);
  for (const UserAction& a : scenario.actions) action_start_s_.push_back(a.start_s);
  scenario_duration_s_ = scenario.duration_s();
  for (std::size_t i = 0; i < session_.targets.size(); ++i) {
    const SessionTarget& t = session_.targets[i];
    for (const int a : t.actions) {
      if (a >= action_count) {
        throw SessionError(session_.file, t.line,
                           "target " + std::to_string(t.id) + ": action index " + std::to_string(a) +
                               " is past the end of scenario " + scenario.name + " (" + std::to_string(action_count) +
                               " actions, indices 0.." + std::to_string(action_count - 1) + ")");
      }
      int& owner = target_of_action_[static_cast<std::size_t>(a)];
      if (owner >= 0) {
        throw SessionError(session_.file, t.line,
                           "target " + std::to_string(t.id) + ": action " + std::to_string(a) + " (" +
                               toString(scenario.actions[static_cast<std::size_t>(a)].kind) +
                               ") already belongs to target " + std::to_string(session_.targets[owner].id) +
                               " (one target at a time: give each action to one target)");
      }
      owner = static_cast<int>(i);
    }
  }
}

int ScriptedTargetSource::actionAt(double t_s) const {
  if (action_start_s_.empty() || !(t_s >= action_start_s_.front()) || t_s >= scenario_duration_s_) return -1;
  // The last action that started at or before t_s (binary search: no allocation).
  const auto it = std::upper_bound(action_start_s_.begin(), action_start_s_.end(), t_s);
  return static_cast<int>(it - action_start_s_.begin()) - 1;
}

const control::HapticTarget& ScriptedTargetSource::update(const UserObservation& user) {
  action_ = actionAt(user.t_s);
  const int active = action_ < 0 ? -1 : target_of_action_[static_cast<std::size_t>(action_)];
  if (active != active_) {
    active_ = active;
    latched_ = false;
    aimed_ = false;
  }
  if (active_ < 0) {
    target_ = control::HapticTarget{};
    return target_;
  }
  const SessionTarget& t = session_.targets[static_cast<std::size_t>(active_)];
  const PredictionParams& params = session_.prediction;
  const Eigen::Vector3d n(std::cos(t.yaw_rad), std::sin(t.yaw_rad), 0.0);
  const double distance_m = n.dot(user.p_BasePalm_m) - t.d_m;
  if (latched_ && distance_m > params.unlatch_distance_m) latched_ = false;
  if (!latched_) {
    // Predict first, then latch: the latched point is the last prediction made before the
    // hand arrived (the gaze's or the hand's, while it still moved toward the plane).
    const ContactPrediction prediction = predictContactPoint(t, params, user);
    const bool first = target_.target_id != t.id;
    const bool informed = prediction.from != ContactPrediction::From::kProjection;
    // A projection only stands in until the hand or the gaze has said something.
    const bool moved = (prediction.p_BaseContact_m - p_BaseContact_m_).norm() > params.deadband_m;
    if (first || (distance_m >= params.latch_distance_m && (informed || !aimed_) && moved)) {
      p_BaseContact_m_ = prediction.p_BaseContact_m;
    }
    aimed_ = aimed_ || informed;
    if (distance_m < params.latch_distance_m) latched_ = true;
  }
  target_.kind = t.kind == SessionTarget::Kind::kDoor ? control::TargetKind::kDoor : control::TargetKind::kStaticWall;
  target_.target_id = t.id;
  target_.wall_yaw_rad = t.yaw_rad;
  target_.sample_index = -1;  // the controller snaps the yaw to its map's samples
  target_.p_BaseContact_m = p_BaseContact_m_;
  if (t.kind == SessionTarget::Kind::kDoor) {
    target_.p_BaseHinge_m = Eigen::Vector3d(t.p_BaseHinge_m.x(), t.p_BaseHinge_m.y(), p_BaseContact_m_.z());
    target_.door_width_m = t.door_width_m;
    target_.door_stiffness_N_per_m = t.door_stiffness_N_per_m;
    target_.door_damping_Ns_per_m = t.door_damping_Ns_per_m;
  } else {
    target_.p_BaseHinge_m.setZero();
    target_.door_width_m = 0.0;
    target_.door_stiffness_N_per_m = 0.0;
    target_.door_damping_Ns_per_m = 0.0;
  }
  return target_;
}

FiniteDifferenceVelocity::FiniteDifferenceVelocity(double window_s) : window_s_(window_s) {
  if (!(window_s > 0.0)) {
    throw std::invalid_argument("FiniteDifferenceVelocity: window_s must be > 0 s (got " + str(window_s) +
                                "; 0.02 s smooths a 1 kHz stream)");
  }
}

const Eigen::Vector3d& FiniteDifferenceVelocity::update(double t_s, const Eigen::Vector3d& p_m) {
  if (count_ > 0 && !(t_s > t_s_[static_cast<std::size_t>(newest_)])) count_ = 0;
  newest_ = (newest_ + 1) % kCapacity;
  t_s_[static_cast<std::size_t>(newest_)] = t_s;
  p_m_[static_cast<std::size_t>(newest_)] = p_m;
  count_ = std::min(count_ + 1, kCapacity);
  if (count_ < 2) {
    v_mps_.setZero();
    return v_mps_;
  }
  // Walk back to the newest sample at least window_s old (or the oldest one kept).
  int back = 1;
  int index = (newest_ - 1 + kCapacity) % kCapacity;
  while (back + 1 < count_ && t_s - t_s_[static_cast<std::size_t>(index)] < window_s_) {
    ++back;
    index = (index - 1 + kCapacity) % kCapacity;
  }
  v_mps_ = (p_m - p_m_[static_cast<std::size_t>(index)]) / (t_s - t_s_[static_cast<std::size_t>(index)]);
  return v_mps_;
}

}  // namespace hwall::sim
