#include "hwall/sim/fault_injection.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "yaml_fields.hpp"

namespace hwall::sim {
namespace {

struct KindName {
  FaultKind kind;
  const char* name;
};
constexpr KindName kKinds[] = {
    {FaultKind::kStateDropout, "state_dropout"},       {FaultKind::kStateDuplicate, "state_duplicate"},
    {FaultKind::kStateOutOfOrder, "state_out_of_order"}, {FaultKind::kTorqueSpike, "torque_spike"},
    {FaultKind::kTorqueBias, "torque_bias"},           {FaultKind::kCommandLoss, "command_loss"},
    {FaultKind::kTargetLoss, "target_loss"},           {FaultKind::kTargetFlood, "target_flood"},
    {FaultKind::kMapRestart, "map_restart"},           {FaultKind::kBoardPush, "board_push"},
    {FaultKind::kBoardSideHit, "board_side_hit"},      {FaultKind::kBoardPull, "board_pull"},
    {FaultKind::kTimeJump, "time_jump"},
};

bool isTorque(FaultKind k) { return k == FaultKind::kTorqueSpike || k == FaultKind::kTorqueBias; }
bool isBoardForce(FaultKind k) {
  return k == FaultKind::kBoardPush || k == FaultKind::kBoardSideHit || k == FaultKind::kBoardPull;
}

bool activeAt(const ScriptedFault& f, double t_s) {
  if (f.kind == FaultKind::kTimeJump) return t_s >= f.start_s;
  return t_s >= f.start_s && t_s < f.start_s + f.duration_s;
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

const char* toString(FaultKind kind) noexcept {
  for (const KindName& k : kKinds)
    if (k.kind == kind) return k.name;
  return "unknown";
}

FaultKind faultKindFromString(const std::string& name) {
  std::string known;
  for (const KindName& k : kKinds) {
    if (name == k.name) return k.kind;
    known += (known.empty() ? "" : ", ") + std::string(k.name);
  }
  throw std::invalid_argument("unknown fault kind '" + name + "' (known: " + known + ")");
}

std::vector<std::string> validateFaultSchedule(const FaultSchedule& schedule, int num_joints) {
  std::vector<std::string> problems;
  for (std::size_t i = 0; i < schedule.faults.size(); ++i) {
    const ScriptedFault& f = schedule.faults[i];
    const std::string who = "fault " + std::to_string(i) + " (" + toString(f.kind) + "): ";
    if (!(std::isfinite(f.start_s) && f.start_s >= 0.0))
      problems.push_back(who + "start_s must be a finite sim time >= 0 s (got " + num(f.start_s) + ")");
    if (f.kind != FaultKind::kTimeJump && !(std::isfinite(f.duration_s) && f.duration_s > 0.0))
      problems.push_back(who + "duration_s must be finite and > 0 s (got " + num(f.duration_s) + ")");
    if (isTorque(f.kind)) {
      if (f.joint < -1 || f.joint >= num_joints)
        problems.push_back(who + "joint must be -1 (every joint) or 0.." + std::to_string(num_joints - 1) + " (got " +
                           std::to_string(f.joint) + ")");
      if (!(std::isfinite(f.magnitude) && f.magnitude != 0.0))
        problems.push_back(who + "magnitude (N m added to the measured torque) must be finite and nonzero (got " +
                           num(f.magnitude) + ")");
    } else if (isBoardForce(f.kind)) {
      if (!(f.magnitude > 0.0 && f.magnitude <= 1000.0))
        problems.push_back(who + "magnitude (N on the board) must be in (0, 1000] (got " + num(f.magnitude) + ")");
    } else if (f.kind == FaultKind::kTargetFlood) {
      if (!(f.magnitude >= 1.0 && f.magnitude <= 1000.0 && f.magnitude == std::floor(f.magnitude)))
        problems.push_back(who + "magnitude (target messages per tick) must be a whole number in 1..1000 (got " +
                           num(f.magnitude) + ")");
    } else if (f.kind == FaultKind::kTimeJump) {
      if (!(std::isfinite(f.magnitude) && f.magnitude != 0.0 && std::abs(f.magnitude) <= 1e6))
        problems.push_back(who + "magnitude (the clock's jump, s) must be finite, nonzero and within +-1e6 s (got " +
                           num(f.magnitude) + ")");
    }
  }
  return problems;
}

FaultScheduleError::FaultScheduleError(const std::string& file, int line, const std::string& problem)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + problem) {}

FaultSchedule parseFaultScheduleString(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw FaultScheduleError(source_name, e.mark.line + 1, std::string("not valid YAML: ") + e.msg);
  }
  using Fields = detail::YamlFields<FaultScheduleError>;
  Fields top(root, source_name, "fault schedule");
  const YAML::Node list = top.node("faults");
  if (!list || !list.IsSequence())
    top.fail(top.at("faults"), "fault schedule: 'faults' must be a list of {kind, start_s, duration_s, ...}");
  top.checkNoUnknown();
  FaultSchedule schedule;
  for (std::size_t i = 0; i < list.size(); ++i) {
    Fields f(list[i], source_name, "fault " + std::to_string(i));
    ScriptedFault fault;
    const std::string kind = f.text("kind");
    try {
      fault.kind = faultKindFromString(kind);
    } catch (const std::invalid_argument& e) {
      f.fail(f.at("kind"), e.what());
    }
    fault.start_s = f.nonNegative("start_s", 0.0);
    fault.duration_s = fault.kind == FaultKind::kTimeJump ? f.number("duration_s", 0.0) : f.positive("duration_s");
    fault.joint = static_cast<int>(f.number("joint", -1.0));
    fault.magnitude = f.number("magnitude", 0.0);
    f.checkNoUnknown();
    FaultSchedule one;
    one.faults.push_back(fault);
    const std::vector<std::string> problems = validateFaultSchedule(one);
    if (!problems.empty()) f.fail(list[i], problems.front().substr(problems.front().find(':') + 2));
    schedule.faults.push_back(fault);
  }
  return schedule;
}

FaultSchedule parseFaultScheduleFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FaultScheduleError(path, 0, "cannot open the fault schedule (check the path)");
  std::stringstream text;
  text << in.rdbuf();
  return parseFaultScheduleString(text.str(), path);
}

FaultInjector::FaultInjector(FaultSchedule schedule, int num_joints) : schedule_(std::move(schedule)) {
  const std::vector<std::string> problems = validateFaultSchedule(schedule_, num_joints);
  if (!problems.empty()) {
    std::string all = "FaultInjector: bad fault schedule:";
    for (const std::string& p : problems) all += "\n  " + p;
    throw std::invalid_argument(all);
  }
}

bool FaultInjector::active(FaultKind kind, double t_s) const {
  for (const ScriptedFault& f : schedule_.faults)
    if (f.kind == kind && activeAt(f, t_s)) return true;
  return false;
}

double FaultInjector::magnitude(FaultKind kind, double t_s) const {
  double sum = 0.0;
  for (const ScriptedFault& f : schedule_.faults)
    if (f.kind == kind && activeAt(f, t_s)) sum += f.magnitude;
  return sum;
}

void FaultInjector::addSensorFaults(double t_s, Eigen::Ref<Eigen::VectorXd> tau_measured_Nm) const {
  for (const ScriptedFault& f : schedule_.faults) {
    if (!isTorque(f.kind) || !activeAt(f, t_s)) continue;
    if (f.joint < 0) tau_measured_Nm.array() += f.magnitude;
    else if (f.joint < tau_measured_Nm.size()) tau_measured_Nm[f.joint] += f.magnitude;
  }
}

bool FaultInjector::sensorFaultActive(double t_s) const {
  return active(FaultKind::kTorqueSpike, t_s) || active(FaultKind::kTorqueBias, t_s);
}

double FaultInjector::timeOffset_s(double t_s) const { return magnitude(FaultKind::kTimeJump, t_s); }

}  // namespace hwall::sim
