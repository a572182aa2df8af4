// The robot state's time base: which states the controller may act on, by their stamps alone.
//
// The rule (docs/controller.md, "State time"): the controller keeps a time base, the time of
// the last state it accepted. A state whose time is in (base, base + max_state_gap_s] is
// accepted and moves the base. Any other state (a repeat, one from the past, one from the far
// future) is an outlier: it is rejected on its own (the last torque command holds for that
// tick, status.fault = kStateTimeRejected) and the base does not move, so one state stamped
// 10^6 s ahead costs one tick, not the session. When state_jump_confirm_states outliers in a
// row agree among themselves (each in (previous, previous + max_state_gap_s] of the one
// before), the clock itself has jumped (a restarted simulator, a driver that changed its
// clock): SAFE_STOP with kStateTimeJump (ahead) or kStateTimeGoesBack (back), and the base
// moves to the new clock, so the next state is good again and resetFault() can leave the
// safe stop. No state of an unknown clock is ever integrated over a jump.
#pragma once

#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"

namespace hwall::control {

// What the controller keeps of the outliers (its time base itself, the last accepted
// state's time, is ControllerData::last_t_s).
struct StateTimeOutliers {
  int count = 0;                   // outlier states in a row that agree among themselves
  double first_t_s = 0.0;          // the first of them, and the last
  double last_t_s = 0.0;
};

// The verdict on one state's time.
enum class StateTimeVerdict {
  kAccepted,   // in (last, last + max_state_gap_s]: last_t_s is still the previous state's
  kRejected,   // an outlier: act as if it never came
  kJumpAhead,  // the clock jumped ahead (confirmed): last_t_s now the previous outlier's
  kJumpBack,   // the clock went back (confirmed): likewise
};

// Classifies a finite t_s against the time base last_t_s and updates the outliers; on a
// confirmed jump moves last_t_s to the previous outlier's time (so the measured period of
// this state is one period of the new clock). Before start (started false) every time is
// accepted. Does not move last_t_s for an accepted state: the caller does once the state
// is used. No allocation, no throw.
StateTimeVerdict checkStateTime(const ControllerConfig& config, double t_s, bool started, double& last_t_s,
                                StateTimeOutliers& outliers) noexcept;

// The fault of a verdict: kNone, kStateTimeRejected, kStateTimeJump, kStateTimeGoesBack.
Fault stateTimeFault(StateTimeVerdict verdict) noexcept;

}  // namespace hwall::control
