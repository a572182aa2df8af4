// Minimum-jerk point-to-point motion (Flash & Hogan 1985), the classic model of a human reach:
// x(t) = x0 + (x1 - x0) s(tau), s = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T. Position,
// velocity and acceleration are continuous, velocity and acceleration are zero at both ends,
// the speed profile is bell-shaped and peaks at tau = 0.5 with 1.875 |x1 - x0| / T.
#pragma once

#include <Eigen/Core>

#include <algorithm>

namespace hwall::sim {

struct MinimumJerkSample {
  double s = 0.0;      // progress in [0, 1]
  double ds_dt = 0.0;  // 1/s
  double d2s_dt2 = 0.0;
};

// Progress at time t of a motion lasting duration_s (> 0); clamped outside [0, duration_s].
inline MinimumJerkSample minimumJerk(double t, double duration_s) {
  MinimumJerkSample out;
  if (t <= 0.0) return out;
  if (t >= duration_s) {
    out.s = 1.0;
    return out;
  }
  const double tau = t / duration_s;
  const double tau2 = tau * tau;
  const double tau3 = tau2 * tau;
  out.s = tau3 * (10.0 - 15.0 * tau + 6.0 * tau2);
  out.ds_dt = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / duration_s;  // 30 tau^2 (1 - tau)^2
  out.d2s_dt2 = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2) / (duration_s * duration_s);
  return out;
}

// Peak speed of a minimum-jerk motion over distance_m in duration_s.
constexpr double minimumJerkPeakSpeed(double distance_m, double duration_s) {
  return 1.875 * distance_m / duration_s;
}

template <int N>
struct MinimumJerkPoint {
  Eigen::Matrix<double, N, 1> p;
  Eigen::Matrix<double, N, 1> v;
  Eigen::Matrix<double, N, 1> a;
};

template <int N>
MinimumJerkPoint<N> minimumJerk(const Eigen::Matrix<double, N, 1>& from, const Eigen::Matrix<double, N, 1>& to,
                                double t, double duration_s) {
  const MinimumJerkSample m = minimumJerk(t, duration_s);
  const Eigen::Matrix<double, N, 1> d = to - from;
  return {from + m.s * d, m.ds_dt * d, m.d2s_dt2 * d};
}

}  // namespace hwall::sim
