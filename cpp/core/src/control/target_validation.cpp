#include "hwall/control/target_validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "hwall/control/door.hpp"
#include "hwall/geometry/angles.hpp"

namespace hwall::control {

namespace {

constexpr double kRadToDeg = 180.0 / geometry::kPi;
// A one-sample map still accepts its own yaw written a little differently.
constexpr double kMinBound_rad = 1e-6;

TargetVerdict reject(Fault fault, const char* format, ...) {
  TargetVerdict v;
  v.fault = fault;
  va_list args;
  va_start(args, format);
  std::vsnprintf(v.message.data(), v.message.size(), format, args);
  va_end(args);
  return v;
}

}  // namespace

double redirectionBound_rad(const map::MapData& map) noexcept {
  const auto& g = map.yaw_samples_rad;
  if (g.size() < 2) return kMinBound_rad;
  double widest = 0.0;
  for (std::size_t i = 1; i < g.size(); ++i) widest = std::max(widest, g[i] - g[i - 1]);
  // Samples going all round the circle: the gap across +-pi counts when it is no wider.
  const double wrap_gap = g.front() + 2.0 * geometry::kPi - g.back();
  if (wrap_gap <= widest * (1.0 + 1e-6)) widest = std::max(widest, wrap_gap);
  return std::max(0.5 * widest, kMinBound_rad);
}

TargetVerdict validateTarget(const ControllerConfig& c, const map::ReachabilityLookup& lookup,
                             const HapticTarget& t) noexcept {
  if (t.kind == TargetKind::kNone) return {};
  if (t.kind != TargetKind::kStaticWall && t.kind != TargetKind::kDoor)
    return reject(Fault::kTargetBadKind, "kind %d is none of NONE (0), STATIC_WALL (1), DOOR (2)",
                  static_cast<int>(t.kind));
  const bool is_door = t.kind == TargetKind::kDoor;
  const char* kind = is_door ? "DOOR" : "STATIC_WALL";
  if (!std::isfinite(t.wall_yaw_rad)) return reject(Fault::kTargetNotFinite, "wall_yaw_rad is %g", t.wall_yaw_rad);
  if (!t.p_BaseContact_m.allFinite())
    return reject(Fault::kTargetNotFinite, "p_BaseContact_m is (%g, %g, %g)", t.p_BaseContact_m.x(),
                  t.p_BaseContact_m.y(), t.p_BaseContact_m.z());
  const double door_fields[] = {t.p_BaseHinge_m.x(), t.p_BaseHinge_m.y(), t.p_BaseHinge_m.z(), t.door_width_m,
                                t.door_stiffness_N_per_m, t.door_damping_Ns_per_m};
  const char* const door_names[] = {"p_BaseHinge_m.x", "p_BaseHinge_m.y", "p_BaseHinge_m.z", "door_width_m",
                                    "door_stiffness_N_per_m", "door_damping_Ns_per_m"};
  for (std::size_t i = 0; i < 6; ++i) {
    if (!std::isfinite(door_fields[i]))
      return reject(Fault::kTargetNotFinite, "%s of a %s target is %g: every field must be finite (0 where unused)",
                    door_names[i], kind, door_fields[i]);
  }
  if (std::abs(t.wall_yaw_rad) > 2.0 * geometry::kPi)
    return reject(Fault::kTargetBadYaw, "wall_yaw_rad %g is beyond +-2 pi: send the yaw of the wall's normal in (-pi, pi]",
                  t.wall_yaw_rad);
  const double distance_m = t.p_BaseContact_m.norm();
  if (distance_m > c.max_target_distance_m)
    return reject(Fault::kTargetOutOfRange, "p_BaseContact_m is %.3f m from the base, beyond max_target_distance_m %.3f m",
                  distance_m, c.max_target_distance_m);
  const auto& samples = lookup.map().yaw_samples_rad;
  const auto sample_count = static_cast<std::int32_t>(samples.size());
  if (t.sample_index < -1 || t.sample_index >= sample_count)
    return reject(Fault::kTargetOutOfRange, "sample_index %d: the map has samples 0..%d (-1: the controller snaps)",
                  static_cast<int>(t.sample_index), static_cast<int>(sample_count - 1));

  const double bound_rad = redirectionBound_rad(lookup.map());
  const std::int32_t sample = t.sample_index >= 0 ? t.sample_index : lookup.snap(t.wall_yaw_rad).sample_index;
  const double sample_yaw = samples[static_cast<std::size_t>(sample)];
  const double redirection = geometry::wrapToPi(sample_yaw - t.wall_yaw_rad);
  if (std::abs(redirection) > bound_rad + 1e-9) {
    if (t.sample_index >= 0)
      return reject(Fault::kTargetSampleMismatch,
                    "sample_index %d (yaw %.1f deg) contradicts wall_yaw_rad %.4f (%.1f deg): %.1f deg apart, the map's "
                    "bound is %.1f deg; send -1 or the nearest sample",
                    static_cast<int>(sample), sample_yaw * kRadToDeg, t.wall_yaw_rad, t.wall_yaw_rad * kRadToDeg,
                    std::abs(redirection) * kRadToDeg, bound_rad * kRadToDeg);
    return reject(Fault::kTargetBadYaw,
                  "wall_yaw_rad %.4f (%.1f deg) is %.1f deg from the map's nearest sample %d (%.1f deg), beyond its "
                  "redirection bound %.1f deg: the map has no board orientation for this wall",
                  t.wall_yaw_rad, t.wall_yaw_rad * kRadToDeg, std::abs(redirection) * kRadToDeg, static_cast<int>(sample),
                  sample_yaw * kRadToDeg, bound_rad * kRadToDeg);
  }
  if (is_door) {
    const double max_width_m = 2.0 * c.max_target_distance_m;
    if (!(t.door_width_m > 0.0 && t.door_width_m <= max_width_m))
      return reject(Fault::kTargetBadDoor, "door_width_m %g must be in (0, %g] (2 max_target_distance_m)", t.door_width_m,
                    max_width_m);
    if (!(t.door_stiffness_N_per_m > 0.0 && t.door_stiffness_N_per_m <= c.door_max_stiffness_N_per_m))
      return reject(Fault::kTargetBadDoor, "door_stiffness_N_per_m %g must be in (0, %g] (door_max_stiffness_N_per_m)",
                    t.door_stiffness_N_per_m, c.door_max_stiffness_N_per_m);
    if (!(t.door_damping_Ns_per_m >= 0.0 && t.door_damping_Ns_per_m <= c.door_max_damping_Ns_per_m))
      return reject(Fault::kTargetBadDoor, "door_damping_Ns_per_m %g must be in [0, %g] (door_max_damping_Ns_per_m)",
                    t.door_damping_Ns_per_m, c.door_max_damping_Ns_per_m);
    // The door the controller builds (DoorModel) turns about this hinge with the board at the
    // sample's yaw: the geometry is judged at that yaw, as the door will be.
    const DoorGeometryCheck g = checkDoorGeometry(t.p_BaseHinge_m, t.p_BaseContact_m, sample_yaw, t.door_width_m);
    switch (g.problem) {
      case DoorGeometryProblem::kNone:
      case DoorGeometryProblem::kNotFinite:  // checked above
        break;
      case DoorGeometryProblem::kBeyondWidth:
        return reject(Fault::kTargetBadDoor,
                      "p_BaseContact_m is %.3f m from the hinge axis, beyond door_width_m %.3f: put the contact on "
                      "the leaf or send the leaf's width",
                      g.radius_m, t.door_width_m);
      case DoorGeometryProblem::kTooNearTheHinge:
        return reject(Fault::kTargetBadDoor,
                      "p_BaseContact_m is %.3f m from the hinge axis, nearer than %.2f m: move the contact along "
                      "the leaf",
                      g.radius_m, kDoorMinRadius_m);
      case DoorGeometryProblem::kHingeOffPlane:
        return reject(Fault::kTargetBadDoor,
                      "p_BaseHinge_m is %.1f deg off the board's plane at sample %d (%.1f deg; at most %.0f): send "
                      "a sample nearer the door's yaw",
                      geometry::radToDeg(g.hinge_off_plane_rad), static_cast<int>(sample), sample_yaw * kRadToDeg,
                      kDoorMaxHingeOffPlane_deg);
    }
  }
  const double margin = c.map_margin_m >= 0.0 ? c.map_margin_m : lookup.defaultMarginM();
  const map::LookupResult r = lookup.lookup(sample_yaw, t.p_BaseContact_m, margin);
  if (r.status == map::LookupStatus::kOutsideGrid || r.status == map::LookupStatus::kInvalidInput)
    return reject(Fault::kTargetOutsideMap,
                  "p_BaseContact_m (%.3f, %.3f, %.3f) is outside the map's grid for sample %d (d %.3f m, z %.3f m): "
                  "the map knows nothing there",
                  t.p_BaseContact_m.x(), t.p_BaseContact_m.y(), t.p_BaseContact_m.z(), static_cast<int>(sample), r.d_m,
                  r.z_m);
  TargetVerdict v;
  v.sample_index = sample;
  v.sample_yaw_rad = sample_yaw;
  v.lookup = r;
  return v;
}

}  // namespace hwall::control
