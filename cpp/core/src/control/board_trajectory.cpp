#include "hwall/control/board_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hwall/geometry/angles.hpp"

namespace hwall::control {

namespace {

constexpr int kAxes = 4;  // x, y, z, yaw
constexpr double kDurationStep_s = 1e-3;
// A duration is feasible when no peak exceeds its limit by more than rounding.
constexpr double kFeasibleRatio = 1.0 + 1e-9;
// Durations are searched by scanning in steps of this factor, then bisecting to 1 ms. A quintic
// from a moving state can be feasible only in a window of durations (too short: jerk; too
// long: an initial acceleration carries the board on too fast); a window narrower than this
// factor may be stepped over, which costs time, never a limit.
constexpr double kScanFactor = 1.15;
// No duration is searched beyond this (11.6 days; keeps the millisecond count an int).
constexpr double kMaxDuration_ms = 1e9;

struct AxisLimits {
  double speed;
  double accel;
  double jerk;
};

// Peak ratios of the rest-to-rest minimum-jerk quintic of unit length over unit time
// (10 s^3 - 15 s^4 + 6 s^5): speed 15/8, acceleration 10/sqrt(3), jerk 60.
constexpr double kRestPeakSpeed = 1.875;
constexpr double kRestPeakAccel = 5.773502691896258;
constexpr double kRestPeakJerk = 60.0;

// The shortest duration of a rest-to-rest quintic of one coordinate over `distance` (m or rad)
// within the limits.
double axisRestToRest_s(double distance, const AxisLimits& limits) {
  const double d = std::fabs(distance);
  return std::max({kRestPeakSpeed * d / limits.speed, std::sqrt(kRestPeakAccel * d / limits.accel),
                   std::cbrt(kRestPeakJerk * d / limits.jerk)});
}

// The quintic in normalised time s = t / T in [0, 1], relative to the start position:
// q(s) = sum_k d[k] s^k, from q = 0, q' = w = v0 T, q'' = u = a0 T^2 to q = h at rest.
struct NormalisedQuintic {
  double d[6];
};

NormalisedQuintic quinticToRest(double h, double w, double u) {
  return {{0.0, w, 0.5 * u, 10.0 * h - 6.0 * w - 1.5 * u, -15.0 * h + 8.0 * w + 1.5 * u,
           6.0 * h - 3.0 * w - 0.5 * u}};
}

// Where a minimum-jerk stop from (v0, a0) over T with free end position ends: the free end
// makes the fifth-order coefficient vanish (a quartic), h = v0 T / 2 + a0 T^2 / 12.
double brakeDistance(double w, double u) { return 0.5 * w + u / 12.0; }

double horner(const double* c, int degree, double s) {
  double value = c[degree];
  for (int k = degree - 1; k >= 0; --k) {
    value = value * s + c[k];
  }
  return value;
}

// The root in [lo, hi] of the cubic c, monotone there with values of opposite signs f_lo, f_hi:
// Newton's method from the secant point, kept inside the bracket (bisecting when a step leaves
// it). It serves a peak that is stationary at the root, so the root's error enters squared.
double monotoneCubicRoot(const double c[4], double lo, double hi, double f_lo, double f_hi) {
  constexpr double kTolerance = 1e-8;  // in s: the peak is then exact to ~1e-16 relative
  const double dc[3] = {c[1], 2.0 * c[2], 3.0 * c[3]};
  double s = lo + (hi - lo) * f_lo / (f_lo - f_hi);
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double f = horner(c, 3, s);
    if (f == 0.0) {
      return s;
    }
    if ((f < 0.0) == (f_lo < 0.0)) {
      lo = s;
    } else {
      hi = s;
    }
    const double slope = horner(dc, 2, s);
    const double newton = slope != 0.0 ? s - f / slope : lo - 1.0;
    const double next = (newton > lo && newton < hi) ? newton : 0.5 * (lo + hi);
    if (std::fabs(next - s) < kTolerance) {
      return next;
    }
    s = next;
  }
  return s;
}

// Roots in (0, 1) of c0 + c1 s + c2 s^2, ascending; returns their count. The cancellation-free
// form stays exact when c2 is tiny (the large root then leaves (0, 1)).
int quadraticRootsInUnit(double c0, double c1, double c2, double roots[2]) {
  int count = 0;
  auto keep = [&](double s) {
    if (s > 0.0 && s < 1.0) {
      roots[count++] = s;
    }
  };
  if (c2 == 0.0) {
    if (c1 != 0.0) {
      keep(-c0 / c1);
    }
    return count;
  }
  const double discriminant = c1 * c1 - 4.0 * c2 * c0;
  if (discriminant < 0.0) {
    return 0;
  }
  const double q = -0.5 * (c1 + std::copysign(std::sqrt(discriminant), c1));
  if (q == 0.0) {  // c1 = c0 = 0: a double root at 0
    return 0;
  }
  keep(q / c2);
  keep(c0 / q);
  if (count == 2 && roots[0] > roots[1]) {
    std::swap(roots[0], roots[1]);
  }
  return count;
}

// Whether |v|, |a| and |j| stay within the limits over the whole quintic, from the extrema of
// its derivatives: jerk (a quadratic in s) at the ends or its vertex; acceleration at the ends
// or where jerk vanishes; speed at the ends or where acceleration (a cubic, monotone between
// the zeros of jerk) vanishes. Cheapest first, out at the first excess.
bool withinLimits(const NormalisedQuintic& q, double duration_s, const AxisLimits& limits) {
  const double* d = q.d;
  const double T = duration_s;
  // The limits in normalised time: d^k q / ds^k = T^k d^k p / dt^k.
  const double max_jerk = limits.jerk * T * T * T * kFeasibleRatio;
  const double max_accel = limits.accel * T * T * kFeasibleRatio;
  const double max_speed = limits.speed * T * kFeasibleRatio;

  const double jerk[3] = {6.0 * d[3], 24.0 * d[4], 60.0 * d[5]};
  if (std::fabs(jerk[0]) > max_jerk || std::fabs(jerk[0] + jerk[1] + jerk[2]) > max_jerk) {
    return false;
  }
  if (jerk[2] != 0.0) {
    const double vertex = -jerk[1] / (2.0 * jerk[2]);
    if (vertex > 0.0 && vertex < 1.0 && std::fabs(horner(jerk, 2, vertex)) > max_jerk) {
      return false;
    }
  }

  // Segment ends: 0, the zeros of jerk in (0, 1), 1.
  double ends[4] = {0.0, 0.0, 0.0, 0.0};
  const int jerk_zeros = quadraticRootsInUnit(jerk[0], jerk[1], jerk[2], ends + 1);
  const int end_count = jerk_zeros + 2;
  ends[end_count - 1] = 1.0;
  const double accel[4] = {2.0 * d[2], 6.0 * d[3], 12.0 * d[4], 20.0 * d[5]};
  double accel_at[4];
  for (int i = 0; i < end_count; ++i) {
    accel_at[i] = horner(accel, 3, ends[i]);
    if (std::fabs(accel_at[i]) > max_accel) {
      return false;
    }
  }

  const double velocity[5] = {d[1], 2.0 * d[2], 3.0 * d[3], 4.0 * d[4], 5.0 * d[5]};
  for (int i = 0; i < end_count; ++i) {
    if (std::fabs(horner(velocity, 4, ends[i])) > max_speed) {
      return false;
    }
    if (i > 0 && ((accel_at[i - 1] < 0.0 && accel_at[i] > 0.0) ||
                  (accel_at[i - 1] > 0.0 && accel_at[i] < 0.0))) {
      const double s =
          monotoneCubicRoot(accel, ends[i - 1], ends[i], accel_at[i - 1], accel_at[i]);
      if (std::fabs(horner(velocity, 4, s)) > max_speed) {
        return false;
      }
    }
  }
  return true;
}

struct DurationSearch {
  bool found = false;
  int duration_ms = 0;
};

// The shortest whole number of milliseconds n in [1, max_ms] for which quintic_of(axis, T)
// keeps every axis within its limits, searched from guess_ms: scan down (from a feasible guess)
// or up (from an infeasible one) by kScanFactor to bracket the boundary, then bisect it. What
// it returns is always feasible.
template <typename QuinticOf>
DurationSearch shortestWithinLimits(const QuinticOf& quintic_of, const AxisLimits (&limits)[kAxes],
                                    int guess_ms, int max_ms) {
  auto feasible = [&](int n) {
    const double T = n * kDurationStep_s;
    for (int i = 0; i < kAxes; ++i) {
      if (!withinLimits(quintic_of(i, T), T, limits[i])) {
        return false;
      }
    }
    return true;
  };
  int lo = 0;  // largest known infeasible, 0 = none
  int hi = 0;  // smallest known feasible, 0 = none
  const int n = std::clamp(guess_ms, 1, max_ms);
  if (feasible(n)) {
    hi = n;
    // From rest the guess is the exact minimum: one more look settles it.
    if (n > 1 && !feasible(n - 1)) {
      return {true, n};
    }
    while (hi > 1) {
      const int m = std::max(1, std::min(hi - 1, static_cast<int>(hi / kScanFactor)));
      if (!feasible(m)) {
        lo = m;
        break;
      }
      hi = m;
    }
  } else {
    lo = n;
    while (hi == 0 && lo < max_ms) {
      const int m =
          std::min(max_ms, std::max(lo + 1, static_cast<int>(std::ceil(lo * kScanFactor))));
      if (feasible(m)) {
        hi = m;
      } else {
        lo = m;
      }
    }
    if (hi == 0) {
      return {};
    }
  }
  while (lo > 0 && hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    if (feasible(mid)) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return {true, hi};
}

// The limits a plan from `state` must keep, per coordinate. A limit the state already exceeds
// (only by rounding: every quintic followed keeps the limits) cannot be undone at once; the
// plan then only must not exceed it further.
// Cylindrical paths: the azimuth's limits are the board's along the arc at radius_m (the
// farthest from the axis that the move goes), so the arc keeps the linear limits.
void planningLimits(const BoardMotionLimits& limits, const BoardState& state, double radius_m,
                    AxisLimits (&out)[kAxes]) {
  const double arc_scale =
      limits.path == BoardPath::kCylindrical ? 1.0 / std::max(radius_m, limits.min_arc_radius_m) : 1.0;
  for (int i = 0; i < kAxes; ++i) {
    const bool yaw = i == 3;
    const double scale = i == 1 ? arc_scale : 1.0;
    out[i] = {std::max(yaw ? limits.yaw_rate_rad_s : scale * limits.speed_mps, std::fabs(state.vel[i])),
              std::max(yaw ? limits.yaw_accel_rad_s2 : scale * limits.accel_mps2, std::fabs(state.acc[i])),
              yaw ? limits.yaw_jerk_rad_s3 : scale * limits.jerk_mps3};
  }
}

// Coefficients in t (s) from the normalised quintics of duration T, starting at start_pos.
template <typename QuinticOf>
Eigen::Matrix<double, 4, 6> coefficients(const QuinticOf& quintic_of, double T,
                                         const Eigen::Vector4d& start_pos) {
  Eigen::Matrix<double, 4, 6> coeff;
  for (int i = 0; i < kAxes; ++i) {
    const NormalisedQuintic q = quintic_of(i, T);
    double T_power = 1.0;
    for (int k = 0; k < 6; ++k) {
      coeff(i, k) = q.d[k] / T_power;
      T_power *= T;
    }
    coeff(i, 0) = start_pos[i];
  }
  return coeff;
}

int toMilliseconds(double duration_s) {
  return static_cast<int>(std::min(std::ceil(duration_s / kDurationStep_s), kMaxDuration_ms));
}

// A quintic per coordinate to follow from a state, if one keeps the limits.
struct Quintics {
  bool found = false;
  int duration_ms = 0;
  double duration_s = 0.0;
  Eigen::Matrix<double, 4, 6> coeff = Eigen::Matrix<double, 4, 6>::Zero();
  Eigen::Vector4d end = Eigen::Vector4d::Zero();
};

// The shortest rest-to-rest duration (whole ms) from `from` to `to`: exact, no search needed.
int restToRest_ms(const BoardMotionLimits& limits, const Eigen::Vector4d& from,
                  const Eigen::Vector4d& to) {
  AxisLimits axis_limits[kAxes];
  planningLimits(limits, BoardState{}, std::max(from[0], to[0]), axis_limits);
  int duration_ms = 0;
  for (int i = 0; i < kAxes; ++i) {
    duration_ms =
        std::max(duration_ms, toMilliseconds(axisRestToRest_s(to[i] - from[i], axis_limits[i])));
  }
  return duration_ms;
}

// The shortest quintics from `state` to `goal` at rest, if one of at most max_ms keeps the
// limits.
Quintics directQuintics(const BoardMotionLimits& limits, const BoardState& state,
                        const Eigen::Vector4d& goal, int max_ms) {
  AxisLimits axis_limits[kAxes];
  planningLimits(limits, state, std::max(state.pos[0], goal[0]), axis_limits);
  const Eigen::Vector4d h = goal - state.pos;
  // Exact from rest; from motion only where the search starts.
  int guess_ms = 1;
  for (int i = 0; i < kAxes; ++i) {
    guess_ms = std::max(guess_ms, toMilliseconds(axisRestToRest_s(h[i], axis_limits[i])));
  }
  auto quintic_of = [&](int i, double T) {
    return quinticToRest(h[i], state.vel[i] * T, state.acc[i] * T * T);
  };
  Quintics quintics;
  if (max_ms < 1) {
    return quintics;
  }
  const DurationSearch search = shortestWithinLimits(quintic_of, axis_limits, guess_ms, max_ms);
  if (search.found) {
    quintics.found = true;
    quintics.duration_ms = search.duration_ms;
    quintics.duration_s = search.duration_ms * kDurationStep_s;
    quintics.coeff = coefficients(quintic_of, quintics.duration_s, state.pos);
    quintics.end = goal;
  }
  return quintics;
}

// The shortest minimum-jerk stop from `state` (the end position free) that keeps the limits,
// if one of at most max_ms does.
Quintics brakeQuintics(const BoardMotionLimits& limits, const BoardState& state, int max_ms) {
  Quintics quintics;
  if (max_ms < 1) {
    return quintics;
  }
  AxisLimits axis_limits[kAxes];
  // A brake hardly changes r: the arc's limits at the present radius.
  planningLimits(limits, state, state.pos[0], axis_limits);
  double guess_s = kDurationStep_s;
  for (int i = 0; i < kAxes; ++i) {
    // The brake's own peaks when it starts at constant speed v: 1.5 v / T and 6 v / T^2.
    const double v = std::fabs(state.vel[i]);
    guess_s = std::max({guess_s, 1.5 * v / axis_limits[i].accel,
                        std::sqrt(6.0 * v / axis_limits[i].jerk),
                        std::fabs(state.acc[i]) / axis_limits[i].jerk});
  }
  auto quintic_of = [&](int i, double T) {
    const double w = state.vel[i] * T;
    const double u = state.acc[i] * T * T;
    return quinticToRest(brakeDistance(w, u), w, u);
  };
  const DurationSearch search =
      shortestWithinLimits(quintic_of, axis_limits, toMilliseconds(guess_s), max_ms);
  if (search.found) {
    const double T = search.duration_ms * kDurationStep_s;
    quintics.found = true;
    quintics.duration_ms = search.duration_ms;
    quintics.duration_s = T;
    quintics.coeff = coefficients(quintic_of, T, state.pos);
    for (int i = 0; i < kAxes; ++i) {
      quintics.end[i] = state.pos[i] + brakeDistance(state.vel[i] * T, state.acc[i] * T * T);
    }
  }
  return quintics;
}

void requirePositive(double value, const char* name) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument(std::string("BoardMotionLimits.") + name + " = " +
                                std::to_string(value) + " must be finite and positive");
  }
}

}  // namespace

Eigen::Isometry3d boardPose(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  Eigen::Isometry3d X_BasePanel = Eigen::Isometry3d::Identity();
  X_BasePanel.linear() << -s, 0.0, c,  //
      c, 0.0, s,                       //
      0.0, 1.0, 0.0;
  X_BasePanel.translation() = p_BasePanel_m;
  return X_BasePanel;
}

void BoardTrajectory::validate(const BoardMotionLimits& limits) {
  requirePositive(limits.speed_mps, "speed_mps");
  requirePositive(limits.accel_mps2, "accel_mps2");
  requirePositive(limits.jerk_mps3, "jerk_mps3");
  requirePositive(limits.yaw_rate_rad_s, "yaw_rate_rad_s");
  requirePositive(limits.yaw_accel_rad_s2, "yaw_accel_rad_s2");
  requirePositive(limits.yaw_jerk_rad_s3, "yaw_jerk_rad_s3");
  requirePositive(limits.replan_tolerance_m, "replan_tolerance_m");
  requirePositive(limits.replan_tolerance_rad, "replan_tolerance_rad");
  requirePositive(limits.min_arc_radius_m, "min_arc_radius_m");
}

BoardTrajectory::BoardTrajectory(const BoardMotionLimits& limits) : limits_(limits) {
  validate(limits_);
}

TrajectoryResult BoardTrajectory::reset(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) noexcept {
  if (!p_BasePanel_m.allFinite() || !std::isfinite(yaw_rad)) {
    return TrajectoryResult::kInvalidInput;
  }
  path_ = BoardState{};
  path_.pos = toPath(p_BasePanel_m, yaw_rad, 0.0);
  goal_ = path_.pos;
  plan_end_ = path_.pos;
  coeff_.setZero();
  duration_s_ = 0.0;
  elapsed_s_ = 0.0;
  moving_ = false;
  goal_pending_ = false;
  updateCartesian();
  return TrajectoryResult::kArrived;
}

TrajectoryResult BoardTrajectory::setGoal(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad) noexcept {
  if (!p_BasePanel_m.allFinite() || !std::isfinite(yaw_rad)) {
    return TrajectoryResult::kInvalidInput;
  }
  const Eigen::Vector4d goal = toPath(p_BasePanel_m, path_.pos[3] + geometry::angleDifference(yaw_rad, path_.pos[3]),
                                     path_.pos[1]);
  const double moved_m = (goal.head<3>() - goal_.head<3>()).norm();
  const double turned_rad = std::fabs(geometry::angleDifference(goal[3], goal_[3]));
  const bool unchanged = moving_ ? (moved_m <= limits_.replan_tolerance_m &&
                                    turned_rad <= limits_.replan_tolerance_rad)
                                 : goal == goal_;
  if (!unchanged) {
    goal_ = goal;
    plan();
    updateCartesian();
  }
  return moving_ ? TrajectoryResult::kMoving : TrajectoryResult::kArrived;
}

int BoardTrajectory::remainingWholeMs() const {
  return static_cast<int>(std::floor((duration_s_ - elapsed_s_) / kDurationStep_s + 1e-9));
}

void BoardTrajectory::plan() {
  goal_pending_ = false;
  if (!moving_) {
    if (goal_ == path_.pos) {
      return;
    }
    // From rest the search finds the exact minimum; only a goal too far to reach in
    // kMaxDuration_ms is not found, and then the board stays.
    const Quintics direct =
        directQuintics(limits_, path_, goal_, static_cast<int>(kMaxDuration_ms));
    if (direct.found) {
      follow(direct.coeff, direct.duration_s, direct.end);
    }
    return;
  }
  // From motion, the quintic straight to the goal may break a limit at every duration, or be
  // slow (after a reversal it swings out and back); stopping first and going from rest may
  // arrive sooner. The stop is a brake, or the rest of the current quintic if that ends sooner.
  const int remaining_ms = remainingWholeMs();
  const Quintics brake = brakeQuintics(limits_, path_, remaining_ms - 1);
  const int stop_ms = brake.found ? brake.duration_ms : remaining_ms;
  const Eigen::Vector4d& stop_end = brake.found ? brake.end : plan_end_;
  const int via_rest_ms = stop_ms + restToRest_ms(limits_, stop_end, goal_);
  // Going straight is worth it only if it is not later.
  const Quintics direct = directQuintics(limits_, path_, goal_, via_rest_ms);
  if (direct.found) {
    follow(direct.coeff, direct.duration_s, direct.end);
    return;
  }
  if (brake.found) {
    follow(brake.coeff, brake.duration_s, brake.end);
  }
  goal_pending_ = true;  // planned from rest when the stop ends
}

void BoardTrajectory::follow(const Eigen::Matrix<double, 4, 6>& coeff, double duration_s,
                             const Eigen::Vector4d& end) {
  coeff_ = coeff;
  duration_s_ = duration_s;
  elapsed_s_ = 0.0;
  plan_end_ = end;
  moving_ = true;
}

void BoardTrajectory::stop() noexcept {
  goal_pending_ = false;
  if (!moving_) {
    goal_ = path_.pos;
    updateCartesian();
    return;
  }
  // A brake that does not end sooner than the current quintic is no better than it.
  const Quintics brake = brakeQuintics(limits_, path_, remainingWholeMs() - 1);
  if (brake.found) {
    follow(brake.coeff, brake.duration_s, brake.end);
  }
  goal_ = plan_end_;
  updateCartesian();
}

void BoardTrajectory::retime(double scale) noexcept {
  if (!moving_ || !(scale >= 0.0 && scale < 1.0)) {
    return;
  }
  path_.vel *= scale;
  path_.acc *= scale * scale;
  if (path_.vel.isZero(0.0) && path_.acc.isZero(0.0)) {
    // At rest (a paused path): from rest a plan always exists.
    moving_ = false;
    elapsed_s_ = duration_s_ = 0.0;
    plan();
    updateCartesian();
    return;
  }
  // The current quintic no longer describes this state: its remaining time must not bound
  // the stop that plan() weighs (and its end is no fallback), so the bound is the search's.
  elapsed_s_ = 0.0;
  duration_s_ = kMaxDuration_ms * kDurationStep_s;
  plan();
  updateCartesian();
}

TrajectoryResult BoardTrajectory::step(double dt_s) noexcept {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) {
    return TrajectoryResult::kInvalidInput;
  }
  if (moving_) {
    elapsed_s_ += dt_s;
    // Durations are whole milliseconds and steps usually are too: the sum of steps may land
    // a rounding error short of the end, which is the end.
    if (elapsed_s_ >= duration_s_ - 1e-9) {
      path_.pos = plan_end_;
      path_.vel.setZero();
      path_.acc.setZero();
      moving_ = false;
      elapsed_s_ = duration_s_;
      if (goal_pending_) {
        plan();  // from rest: always possible
      }
    } else {
      const double t = elapsed_s_;
      for (int i = 0; i < kAxes; ++i) {
        const auto c = coeff_.row(i);
        path_.pos[i] = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        path_.vel[i] =
            c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        path_.acc[i] = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
      }
    }
    updateCartesian();
  }
  return moving_ ? TrajectoryResult::kMoving : TrajectoryResult::kArrived;
}

Eigen::Matrix<double, 6, 1> BoardTrajectory::twist() const {
  Eigen::Matrix<double, 6, 1> V;
  V << state_.vel.head<3>(), 0.0, 0.0, state_.vel[3];
  return V;
}

Eigen::Matrix<double, 6, 1> BoardTrajectory::accel() const {
  Eigen::Matrix<double, 6, 1> A;
  A << state_.acc.head<3>(), 0.0, 0.0, state_.acc[3];
  return A;
}

Eigen::Vector4d BoardTrajectory::toPath(const Eigen::Vector3d& p_BasePanel_m, double yaw_rad,
                                        double near_azimuth_rad) const {
  Eigen::Vector4d path;
  if (limits_.path == BoardPath::kCartesian) {
    path << p_BasePanel_m, yaw_rad;
    return path;
  }
  // The azimuth is taken next to near_azimuth_rad, so the board goes round the short way.
  const double azimuth = std::atan2(p_BasePanel_m.y(), p_BasePanel_m.x());
  path << std::hypot(p_BasePanel_m.x(), p_BasePanel_m.y()),
      near_azimuth_rad + geometry::angleDifference(azimuth, near_azimuth_rad), p_BasePanel_m.z(), yaw_rad;
  return path;
}

void BoardTrajectory::updateCartesian() {
  if (limits_.path == BoardPath::kCartesian) {
    state_ = path_;
    goal_cartesian_ = goal_;
    return;
  }
  // p = r e_r + z e_z with e_r = (cos a, sin a, 0), e_a = (-sin a, cos a, 0):
  //   p'  = r' e_r + r a' e_a + z' e_z
  //   p'' = (r'' - r a'^2) e_r + (r a'' + 2 r' a') e_a + z'' e_z
  const double r = path_.pos[0], a = path_.pos[1];
  const double rd = path_.vel[0], ad = path_.vel[1];
  const double rdd = path_.acc[0], add = path_.acc[1];
  const Eigen::Vector3d e_r(std::cos(a), std::sin(a), 0.0), e_a(-std::sin(a), std::cos(a), 0.0);
  state_.pos << r * e_r + Eigen::Vector3d(0.0, 0.0, path_.pos[2]), path_.pos[3];
  state_.vel << rd * e_r + (r * ad) * e_a + Eigen::Vector3d(0.0, 0.0, path_.vel[2]), path_.vel[3];
  state_.acc << (rdd - r * ad * ad) * e_r + (r * add + 2.0 * rd * ad) * e_a + Eigen::Vector3d(0.0, 0.0, path_.acc[2]),
      path_.acc[3];
  goal_cartesian_ << goal_[0] * std::cos(goal_[1]), goal_[0] * std::sin(goal_[1]), goal_[2], goal_[3];
}

}  // namespace hwall::control
