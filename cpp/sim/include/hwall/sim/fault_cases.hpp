// The catalogue of injected faults of issue 11 (deliverable 3), each a short closed-loop run on
// the simulated rig with one documented outcome: the gtests (tests/cpp/test_fault_injection.cpp)
// check every case's outcome and the benchmark (bench/faults.cpp) prints it as a row. The
// documented behaviour of each case is docs/faults.md's table; this file holds its numbers.
//
// Every case is one touch of a static wall at a fixed reachable point (base (0.80, 0, 0.40) m,
// yaw 0): the target is streamed from t = 0, the user stands in front of the wall, looks,
// reaches (0.7 s), pushes along -n up to 30 N (150 N in the push case), holds the plateau,
// releases, lowers the hand and stands. A fault is placed in one phase of that touch:
//   approach  the board waits at the contact point before the reach (or mid-reach);
//   hold      the palm presses on the 30 N plateau (HOLD).
// Outcome, judged on DART's truth: the modes the controller went through, the peak contact
// force (the palm's true normal force through a 5-tick median, plus any scripted force on the
// board along -n), the peak true board speed, and whether the controller recovered (at the end
// of the run: the documented end mode, the board arrived at the target, no fault).
#pragma once

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_lookup.hpp"
#include "hwall/model/robot_model.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/sim/fault_injection.hpp"

namespace hwall::sim {

enum class FaultPhase { kBeforeReach, kMidReach, kHold };
const char* toString(FaultPhase phase) noexcept;

struct FaultCase {
  std::string name;        // the benchmark row, e.g. "state_dropout_20ms"
  ScriptedFault fault;     // start_s relative to the phase's start (see runFaultCase)
  bool inject = true;      // false: the fault's times only set the judged window (the user's own 150 N push)
  FaultPhase phase = FaultPhase::kHold;
  double push_peak_N = 30.0;  // the user's push plateau (150: beyond the ISO/TS 15066 hand limit)
  // The documented outcome (docs/faults.md):
  bool safe_stop_allowed = false;       // SAFE_STOP somewhere in the run is the documented reaction
  hwall::control::Mode end_mode = hwall::control::Mode::kApproach;  // at the end of the run
  double force_cap_N = 140.0;           // peak contact force (ISO/TS 15066 palm: 140 N quasi-static, 280 N transient)
  bool must_yield = false;              // the board gives way along -n by >= kYieldMin_m while the user pushes
  bool must_see_mode_during = false;    // `mode_during` is reached while the fault is active
  hwall::control::Mode mode_during = hwall::control::Mode::kIdle;
  std::string documented;               // one line: what the controller does
};

// The yield that counts as "the board gave way": beyond the 30 N hold's deflection (about 2 mm
// at 20 kN/m) by a clear margin.
constexpr double kYieldMin_m = 0.01;
// A documented SAFE_STOP is reset by the operator this long after it (the arm has come to rest).
constexpr double kOperatorReset_s = 0.5;

struct FaultOutcome {
  std::string name;
  std::set<hwall::control::Mode> modes_seen;          // over the whole run
  std::set<hwall::control::Mode> modes_during_fault;  // while the fault was active (+ 20 ms)
  hwall::control::Mode end_mode = hwall::control::Mode::kIdle;
  hwall::control::Fault end_fault = hwall::control::Fault::kNone;
  bool end_arrived = false;
  bool safe_stop = false;
  hwall::control::Fault safe_stop_fault = hwall::control::Fault::kNone;  // the first SAFE_STOP's reason
  int operator_resets = 0;         // resets of a documented SAFE_STOP (kOperatorReset_s after it)
  double peak_contact_N = 0.0;     // from the fault's start to 1 s after its end
  double peak_board_speed_mps = 0.0;
  double yield_m = 0.0;            // the board's largest displacement along -n from its pose at the fault's start
  bool recovered = false;          // end mode as documented, board arrived, no fault
  bool handled = false;            // every documented condition held
  std::string failed;              // which condition did not hold (empty when handled)
  double fault_start_s = 0.0;      // absolute sim time
  double fault_end_s = 0.0;
  FaultCounters counters;          // what the layer did
  std::size_t ticks = 0;
};

// The faults (docs/faults.md), in the benchmark's order.
std::vector<FaultCase> faultCatalogue();

// Runs one case on `config` (its rig, controller and map path; config.faults is replaced by the
// case's fault). Shares a loaded model and map when given (tests run many cases).
FaultOutcome runFaultCase(const FaultCase& c, const ClosedLoopConfig& config, const hwall::model::RobotModel& model,
                          std::shared_ptr<const hwall::map::ReachabilityLookup> map);

}  // namespace hwall::sim
