// A scripted fault layer for the closed loop (hwall::sim::ClosedLoop): faults on the robot's
// state stream, its torque sensors, its command link, the VR side's target stream, the map's
// answers, the board (a user's hand or body hitting it) and the clock, each with a start time
// and a duration in sim time. The schedule comes from code (FaultSchedule) or from YAML
// (parseFaultSchedule*, format in docs/faults.md):
//
//   faults:
//     - {kind: state_dropout, start_s: 2.0, duration_s: 0.02}
//     - {kind: torque_spike, start_s: 3.0, duration_s: 0.002, joint: 2, magnitude: 20}
//
// What each kind does (the ClosedLoop applies it; "active" is start_s <= t < start_s +
// duration_s, t the sim time of the state after the step, or the step's start time for forces
// on the board):
//   state_dropout      the controller gets no state (no update()); the rig keeps stepping with the
//                      last command it received, aged by its command link (RigWorldConfig::
//                      command_timeout_s: zero torque once stale on today's rig).
//   state_duplicate    every active tick the controller gets the state twice (same stamp).
//   state_out_of_order every active tick the controller gets the state, then the previous
//                      tick's state again (an older stamp arriving late).
//   torque_spike       `magnitude` N m added to joint `joint`'s measured torque (-1: every joint)
//                      while active (a sensor glitch: keep it a few ms).
//   torque_bias        the same as a step: for a long duration (a drifting sensor).
//   command_loss       the controller's commands do not reach the rig (the rig ages the last
//                      one it received).
//   target_loss        the VR side's target messages stop (tracking lost mid-reach).
//   target_flood       `magnitude` target messages per tick (whole number >= 1), each a copy of
//                      the streamed target with its contact point moved by up to 5 mm.
//   map_restart        the map node restarts: the VR side has no map answers and sends
//                      "no target" (kind NONE) in place of its target while active (in one
//                      process; the real node's restart is a rostest's job).
//   board_push         `magnitude` N on the board's centre along -n (into the board, as a
//                      hand's push; the user's own palm pushes are scenario actions).
//   board_side_hit     `magnitude` N on the board's edge (+x end of board_link), in the
//                      board's plane toward its centre (a body bumping the edge).
//   board_pull         `magnitude` N on the board's centre along +n (a hand pulling it).
//   time_jump          from start_s on, every time the controller sees (states, targets, the
//                      hand) is `magnitude` s later (a sim clock that jumps); duration_s unused.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace hwall::sim {

enum class FaultKind {
  kStateDropout,
  kStateDuplicate,
  kStateOutOfOrder,
  kTorqueSpike,
  kTorqueBias,
  kCommandLoss,
  kTargetLoss,
  kTargetFlood,
  kMapRestart,
  kBoardPush,
  kBoardSideHit,
  kBoardPull,
  kTimeJump,
};
// "state_dropout", ... (the YAML names).
const char* toString(FaultKind kind) noexcept;
// The kind of a YAML name; throws std::invalid_argument listing the known names.
FaultKind faultKindFromString(const std::string& name);

struct ScriptedFault {
  FaultKind kind = FaultKind::kStateDropout;
  double start_s = 0.0;     // sim time, >= 0
  double duration_s = 0.0;  // > 0 (time_jump: ignored)
  int joint = -1;           // torque faults: 0..6, or -1 for every joint
  // torque_*: N m (finite, nonzero); board_*: N (> 0, <= 1000); target_flood: messages per
  // tick (whole number 1..1000); time_jump: s (finite, nonzero, |.| <= 1e6); otherwise unused.
  double magnitude = 0.0;
};

struct FaultSchedule {
  std::vector<ScriptedFault> faults;
};

// Every problem of the schedule, one line each naming the fault (by index and kind), the field
// and its valid range; empty when valid. num_joints bounds `joint`.
std::vector<std::string> validateFaultSchedule(const FaultSchedule& schedule, int num_joints = 7);

// Thrown for a bad schedule file; what() reads "FILE:LINE: problem (fix)".
class FaultScheduleError : public std::runtime_error {
 public:
  FaultScheduleError(const std::string& file, int line, const std::string& problem);
};
FaultSchedule parseFaultScheduleString(const std::string& yaml_text, const std::string& source_name = "<string>");
FaultSchedule parseFaultScheduleFile(const std::string& path);

// What the layer did (counted by the ClosedLoop), so that a test can check it did what it says.
struct FaultCounters {
  std::size_t states_dropped = 0;      // ticks whose state the controller did not get
  std::size_t states_duplicated = 0;   // extra updates with the same state
  std::size_t states_reordered = 0;    // extra updates with the previous (older) state
  std::size_t sensor_ticks = 0;        // ticks with a torque spike or bias on the seen state
  std::size_t commands_lost = 0;       // controller commands that did not reach the rig
  std::size_t targets_lost = 0;        // target messages that were not sent
  std::size_t targets_flooded = 0;     // extra target messages sent
  std::size_t targets_blanked = 0;     // target messages replaced by "no target" (map_restart)
  std::size_t force_ticks = 0;         // steps with a scripted force on the board
  double time_offset_s = 0.0;          // the clock's current jump
};

// The schedule, asked per tick. Plain queries over the validated schedule (no state).
class FaultInjector {
 public:
  FaultInjector() = default;
  // Throws std::invalid_argument with every problem (validateFaultSchedule).
  explicit FaultInjector(FaultSchedule schedule, int num_joints = 7);

  bool empty() const { return schedule_.faults.empty(); }
  const FaultSchedule& schedule() const { return schedule_; }
  bool active(FaultKind kind, double t_s) const;
  // The sum of the active faults' magnitudes of a kind (board forces, flood counts).
  double magnitude(FaultKind kind, double t_s) const;
  // The added measured torque per joint (spikes and biases) at t_s.
  void addSensorFaults(double t_s, Eigen::Ref<Eigen::VectorXd> tau_measured_Nm) const;
  bool sensorFaultActive(double t_s) const;
  // The clock's jump at t_s (every time_jump with start_s <= t_s).
  double timeOffset_s(double t_s) const;

 private:
  FaultSchedule schedule_;
};

}  // namespace hwall::sim
