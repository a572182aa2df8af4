// Angle wrapping. Yaws of walls come from a VR scene (any real value, often past +-pi after
// the avatar turned a few times); map yaw samples live in (-pi, pi]. These helpers put
// angles into that half-open range exactly, so that snapping and redirection agree on
// which side of the wrap an angle is.
#pragma once

#include <cmath>

namespace hwall::geometry {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;  // exact: a power-of-two scaling of kPi

// angle_rad wrapped into (-pi, pi] (pi is kPi, the double nearest to pi). An angle already
// in range is returned unchanged (bit for bit); others go through std::remainder, which is
// exact, so the only rounding is that of the input itself. -pi maps to +pi. NaN and +-inf
// give NaN: callers that need finite angles check std::isfinite first.
inline double wrapToPi(double angle_rad) noexcept {
  if (angle_rad > -kPi && angle_rad <= kPi) {
    return angle_rad;
  }
  double wrapped_rad = std::remainder(angle_rad, kTwoPi);  // in [-pi, pi]
  if (wrapped_rad <= -kPi) {
    wrapped_rad += kTwoPi;  // -pi exactly: (-pi) + 2 pi == pi exactly in doubles
  }
  return wrapped_rad;
}

// Signed shortest rotation from `from_rad` to `to_rad`, in (-pi, pi]: to == from + result
// (mod 2 pi). A half-turn gives +pi.
inline double angleDifference(double to_rad, double from_rad) noexcept {
  return wrapToPi(wrapToPi(to_rad) - wrapToPi(from_rad));
}

// Unsigned distance between two angles on the circle, in [0, pi].
inline double angularDistance(double a_rad, double b_rad) noexcept {
  return std::fabs(angleDifference(a_rad, b_rad));
}

// Degrees <-> radians, for tests, logs and settings written in degrees.
inline constexpr double degToRad(double angle_deg) noexcept { return angle_deg * (kPi / 180.0); }
inline constexpr double radToDeg(double angle_rad) noexcept { return angle_rad * (180.0 / kPi); }

}  // namespace hwall::geometry
