#include "hwall/control/state_time.hpp"

namespace hwall::control {

namespace {
bool follows(double t_s, double previous_t_s, double max_gap_s) {
  return t_s > previous_t_s && t_s - previous_t_s <= max_gap_s;
}
}  // namespace

StateTimeVerdict checkStateTime(const ControllerConfig& c, double t_s, bool started, double& last_t_s,
                                StateTimeOutliers& o) noexcept {
  if (!started || follows(t_s, last_t_s, c.max_state_gap_s)) {
    o.count = 0;
    return StateTimeVerdict::kAccepted;
  }
  // An outlier. Does it continue the outliers before it (a clock of its own)?
  if (o.count > 0 && follows(t_s, o.last_t_s, c.max_state_gap_s)) {
    ++o.count;
  } else {
    o.count = 1;
    o.first_t_s = t_s;
  }
  const double previous_outlier_t_s = o.last_t_s;
  o.last_t_s = t_s;
  if (o.count < c.state_jump_confirm_states) return StateTimeVerdict::kRejected;
  const bool ahead = o.first_t_s > last_t_s;
  o.count = 0;
  // With a confirm count of 1 there is no previous outlier: one period before this state.
  last_t_s = c.state_jump_confirm_states > 1 ? previous_outlier_t_s : t_s - c.tick_s;
  return ahead ? StateTimeVerdict::kJumpAhead : StateTimeVerdict::kJumpBack;
}

Fault stateTimeFault(StateTimeVerdict verdict) noexcept {
  switch (verdict) {
    case StateTimeVerdict::kAccepted: return Fault::kNone;
    case StateTimeVerdict::kRejected: return Fault::kStateTimeRejected;
    case StateTimeVerdict::kJumpAhead: return Fault::kStateTimeJump;
    case StateTimeVerdict::kJumpBack: return Fault::kStateTimeGoesBack;
  }
  return Fault::kStateTimeRejected;
}

}  // namespace hwall::control
