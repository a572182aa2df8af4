// Which targets the controller acts on (HapticTarget, the VR side's /hwall/target), checked
// once per message before anything is changed: validateTarget(config, map, target) says
// which rule a target breaks (a Fault) and, in words, which field and value (the message).
// The rules, in order (docs/controller.md, "Targets"):
//   kind          NONE, STATIC_WALL or DOOR                                   kTargetBadKind
//   finite        wall_yaw_rad, p_BaseContact_m and every door field, for a static wall
//                 too (a NaN there is a broken sender); finite values in the door fields
//                 of a static wall are ignored (a VR side may reuse one message)  kTargetNotFinite
//   yaw           |wall_yaw_rad| <= 2 pi (one turn either way of any convention)   kTargetBadYaw
//   distance      |p_BaseContact_m| <= max_target_distance_m                       kTargetOutOfRange
//   sample_index  -1 (the controller snaps) or one the map has                     kTargetOutOfRange
//   redirection   the sample (the VR side's or the nearest) within the map's redirection
//                 bound of the yaw (redirectionBound_rad): yaw pi on a map sampled over
//                 -45..45 deg is no wall the map can show; a VR sample_index farther than the
//                 bound from the yaw contradicts it                 kTargetBadYaw / kTargetSampleMismatch
//   door          width in (0, 2 max_target_distance_m], stiffness in (0, door_max_stiffness_N_per_m],
//                 damping in [0, door_max_damping_Ns_per_m]; its geometry at the sample's yaw
//                 (checkDoorGeometry, door.hpp: the contact on the leaf, >= 5 cm from the hinge,
//                 the hinge <= 15 deg off the board's plane)                      kTargetBadDoor
//   map           the contact point inside the map's grid for the sample            kTargetOutsideMap
// Inside the grid but unreachable is no fault: the mode says UNREACHABLE.
#pragma once

#include <array>
#include <cstdint>

#include "hwall/control/controller_config.hpp"
#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_lookup.hpp"

namespace hwall::control {

struct TargetVerdict {
  Fault fault = Fault::kNone;
  // For a valid wall or door: the orientation sample the board takes and the map's answer
  // there (with config.map_margin_m, or the map's margin when that is < 0).
  std::int32_t sample_index = -1;
  double sample_yaw_rad = 0.0;
  map::LookupResult lookup;
  std::array<char, 192> message{};  // "" when valid
};

// Half the widest gap between neighbouring yaw samples (the wrap-around gap only where the
// samples go round the circle evenly enough that it is no wider): the farthest any yaw the
// map is meant for lies from its nearest sample. 1e-6 rad for a one-sample map.
double redirectionBound_rad(const map::MapData& map) noexcept;

// No allocation, no throw: callable on any thread, and from the controller's.
TargetVerdict validateTarget(const ControllerConfig& config, const map::ReachabilityLookup& map,
                             const HapticTarget& target) noexcept;

}  // namespace hwall::control
