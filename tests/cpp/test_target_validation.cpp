// validateTarget (hwall/control/target_validation.hpp): each rule on its own against the
// shipped map, with the message naming the field and the value; then in the controller:
// issue 11's hostile targets (yaw pi, a sample index that contradicts the yaw, NaN in the
// door fields of a static wall, a door of 10^12 N/m) are rejected and the board holds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/control/target_validation.hpp"
#include "hwall/geometry/angles.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/code_rig_loop.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::Fault;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::TargetKind;
using hwall::control::validateTarget;

constexpr double kDeg = M_PI / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::shared_ptr<const hwall::map::ReachabilityLookup> rigMap() {
  static const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(
      hwall::map::readMapFile(std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap"));
  return map;
}

HapticTarget wall(double yaw_rad = 0.0) {
  HapticTarget t;
  t.kind = TargetKind::kStaticWall;
  t.target_id = 5;
  t.wall_yaw_rad = yaw_rad;
  t.p_BaseContact_m = Eigen::Vector3d(0.85, -0.05, 0.45);  // reachable facing yaw 0
  return t;
}

HapticTarget door() {
  HapticTarget t = wall();
  t.kind = TargetKind::kDoor;
  t.p_BaseContact_m = Eigen::Vector3d(0.80, 0.0, 0.50);
  t.p_BaseHinge_m = Eigen::Vector3d(0.80, -0.35, 0.50);
  t.door_width_m = 0.5;
  t.door_stiffness_N_per_m = 300.0;
  t.door_damping_Ns_per_m = 30.0;
  return t;
}

std::string message(const hwall::control::TargetVerdict& v) { return v.message.data(); }

TEST(TargetValidation, TheShippedMapsRedirectionBoundIsHalfItsSampleSpacing) {
  const auto& g = rigMap()->map().yaw_samples_rad;
  ASSERT_GE(g.size(), 2u);
  const double bound = hwall::control::redirectionBound_rad(rigMap()->map());
  EXPECT_NEAR(bound, 0.5 * (g[1] - g[0]), 1e-9);
  // One sample's map: only its own yaw.
  hwall::map::MapData one;
  one.yaw_samples_rad = {0.3};
  EXPECT_LE(hwall::control::redirectionBound_rad(one), 1e-6);
  // Samples evenly round the circle: the gap across +-pi counts.
  hwall::map::MapData round;
  for (int i = 0; i < 24; ++i) round.yaw_samples_rad.push_back(-M_PI + (i + 1) * 15.0 * kDeg);
  EXPECT_NEAR(hwall::control::redirectionBound_rad(round), 7.5 * kDeg, 1e-9);
}

TEST(TargetValidation, GoodWallsAndDoorsPassWithTheirSample) {
  const ControllerConfig c;
  const auto v = validateTarget(c, *rigMap(), wall());
  EXPECT_EQ(v.fault, Fault::kNone) << message(v);
  EXPECT_EQ(message(v), "");
  EXPECT_EQ(v.sample_index, rigMap()->snap(0.0).sample_index);
  EXPECT_TRUE(v.lookup.reachable);
  // A yaw a full turn round is the same wall.
  EXPECT_EQ(validateTarget(c, *rigMap(), wall(2.0 * M_PI)).fault, Fault::kNone);
  EXPECT_EQ(validateTarget(c, *rigMap(), door()).fault, Fault::kNone);
  // Finite junk in the door fields of a static wall is ignored (a VR side may reuse a message).
  HapticTarget junk = wall();
  junk.door_width_m = 3.0;
  junk.door_stiffness_N_per_m = 1e12;
  EXPECT_EQ(validateTarget(c, *rigMap(), junk).fault, Fault::kNone);
  HapticTarget none;
  EXPECT_EQ(validateTarget(c, *rigMap(), none).fault, Fault::kNone);
}

TEST(TargetValidation, AbsurdYawsAreRejected) {
  const ControllerConfig c;
  const auto& g = rigMap()->map().yaw_samples_rad;
  const double bound = hwall::control::redirectionBound_rad(rigMap()->map());
  // Issue 11: yaw pi snapped to sample 0 with a 135 deg redirection.
  auto v = validateTarget(c, *rigMap(), wall(M_PI));
  EXPECT_EQ(v.fault, Fault::kTargetBadYaw);
  EXPECT_NE(message(v).find("wall_yaw_rad 3.1416"), std::string::npos) << message(v);
  EXPECT_EQ(validateTarget(c, *rigMap(), wall(g.back() + bound + 0.01)).fault, Fault::kTargetBadYaw);
  EXPECT_EQ(validateTarget(c, *rigMap(), wall(g.front() - bound - 0.01)).fault, Fault::kTargetBadYaw);
  EXPECT_EQ(validateTarget(c, *rigMap(), wall(g.back() + bound - 0.01)).fault, Fault::kNone);
  v = validateTarget(c, *rigMap(), wall(1e9));
  EXPECT_EQ(v.fault, Fault::kTargetBadYaw);
  EXPECT_NE(message(v).find("2 pi"), std::string::npos) << message(v);
}

TEST(TargetValidation, ASampleIndexThatContradictsTheYawIsRejectedNamingBoth) {
  const ControllerConfig c;
  const auto& g = rigMap()->map().yaw_samples_rad;
  HapticTarget t = wall(g.front());
  t.sample_index = static_cast<std::int32_t>(g.size() - 1);  // the other end of the map
  const auto v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetSampleMismatch);
  EXPECT_NE(message(v).find("sample_index " + std::to_string(g.size() - 1)), std::string::npos) << message(v);
  EXPECT_NE(message(v).find("wall_yaw_rad"), std::string::npos) << message(v);
  // The nearest sample, or a neighbour within the bound, is the VR side's choice.
  t.sample_index = 0;
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kNone);
  t.wall_yaw_rad = 0.5 * (g[0] + g[1]);
  t.sample_index = 1;
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kNone);
}

TEST(TargetValidation, NanInTheDoorFieldsOfAStaticWallIsRejected) {
  const ControllerConfig c;
  HapticTarget t = wall();
  t.door_stiffness_N_per_m = kNaN;
  auto v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetNotFinite);
  EXPECT_NE(message(v).find("door_stiffness_N_per_m of a STATIC_WALL target"), std::string::npos) << message(v);
  t = wall();
  t.p_BaseHinge_m.z() = kNaN;
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kTargetNotFinite);
}

TEST(TargetValidation, DoorParametersOutsideTheirRangesAreRejected) {
  const ControllerConfig c;
  HapticTarget t = door();
  t.door_stiffness_N_per_m = 1e12;  // issue 11: accepted
  auto v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetBadDoor);
  EXPECT_NE(message(v).find("door_stiffness_N_per_m 1e+12 must be in (0, 1000]"), std::string::npos) << message(v);
  t = door();
  t.door_stiffness_N_per_m = c.door_max_stiffness_N_per_m;
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kNone);
  t.door_damping_Ns_per_m = c.door_max_damping_Ns_per_m * 1.01;
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kTargetBadDoor);
  t = door();
  t.door_width_m = 100.0;
  v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetBadDoor);
  EXPECT_NE(message(v).find("door_width_m"), std::string::npos) << message(v);
}

// The door's geometry is part of the target's contract: the walk's door target (session 10)
// passed validateTarget, its wall yaw clamped within the bound of its sample, while its hinge,
// on the leaf the user sees, stood 15.2 deg off the plane of that sample; the controller then
// refused it where it built the door, "door parameters invalid", and a VR side checking its
// targets with validateTarget (the Unity bridge's TargetValidator) could not know.
HapticTarget doorWithHingeOffPlane(double off_deg, double wall_yaw_deg) {
  HapticTarget t = door();  // the sample at yaw 0 (the shipped map has one)
  const double a = off_deg * kDeg, r = 0.35;
  t.p_BaseHinge_m = t.p_BaseContact_m + Eigen::Vector3d(r * std::sin(a), -r * std::cos(a), 0.0);
  t.wall_yaw_rad = wall_yaw_deg * kDeg;
  return t;
}

TEST(TargetValidation, ADoorWhoseHingeIsOffTheSamplesPlaneIsRejectedNamingTheAngle) {
  const ControllerConfig c;
  ASSERT_EQ(rigMap()->snap(0.0).sample_yaw_rad, 0.0);
  // Within the bound: the board's plane turned 14 deg from the leaf is still a door.
  auto v = validateTarget(c, *rigMap(), doorWithHingeOffPlane(14.0, 7.0));
  EXPECT_EQ(v.fault, Fault::kNone) << message(v);
  v = validateTarget(c, *rigMap(), doorWithHingeOffPlane(15.2, 7.5));
  EXPECT_EQ(v.fault, Fault::kTargetBadDoor);
  EXPECT_NE(message(v).find("p_BaseHinge_m is 15.2 deg off the board's plane at sample"), std::string::npos)
      << message(v);
}

TEST(TargetValidation, ADoorContactOffTheLeafIsRejected) {
  const ControllerConfig c;
  HapticTarget t = door();
  t.door_width_m = 0.30;  // the contact is 0.35 m from the hinge
  auto v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetBadDoor);
  EXPECT_NE(message(v).find("0.350 m from the hinge axis, beyond door_width_m 0.300"), std::string::npos) << message(v);
  t = door();
  t.p_BaseHinge_m = t.p_BaseContact_m + Eigen::Vector3d(0.0, -0.03, 0.0);
  v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetBadDoor);
  EXPECT_NE(message(v).find("nearer than 0.05 m"), std::string::npos) << message(v);
}

TEST(TargetValidation, AContactPointOutsideTheMapIsRejected) {
  const ControllerConfig c;
  HapticTarget t = wall();
  // Facing yaw 0 (d = x): a point past one end of the map's d or z grid, within reach distance.
  const auto& map = rigMap()->map();
  const double z_mid = 0.5 * (map.z_grid.origin_m + map.z_grid.last());
  const Eigen::Vector3d candidates[] = {{0.5, 0.0, map.z_grid.last() + 0.05}, {0.5, 0.0, map.z_grid.origin_m - 0.05},
                                        {map.d_grid.last() + 0.05, 0.0, z_mid}, {map.d_grid.origin_m - 0.05, 0.0, z_mid}};
  bool found = false;
  for (const Eigen::Vector3d& p : candidates) {
    if (p.norm() <= c.max_target_distance_m) {
      t.p_BaseContact_m = p;
      found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "the map's grid reaches past max_target_distance_m everywhere";
  const auto v = validateTarget(c, *rigMap(), t);
  EXPECT_EQ(v.fault, Fault::kTargetOutsideMap) << message(v);
  EXPECT_NE(message(v).find("outside the map's grid"), std::string::npos) << message(v);
  t.p_BaseContact_m = Eigen::Vector3d(1.7, 0.0, 0.5);
  EXPECT_EQ(validateTarget(c, *rigMap(), t).fault, Fault::kTargetOutOfRange);
}

// The controller: each of issue 11's targets is rejected, the board holds, the status names
// the problem.
class HostileTarget : public ::testing::TestWithParam<int> {};

TEST_P(HostileTarget, IsRejectedAndTheBoardHolds) {
  HapticTarget t = wall();
  Fault expected = Fault::kNone;
  switch (GetParam()) {
    case 0: t.wall_yaw_rad = M_PI; expected = Fault::kTargetBadYaw; break;
    case 1: t.sample_index = static_cast<std::int32_t>(rigMap()->map().yaw_samples_rad.size() - 1);
            expected = Fault::kTargetSampleMismatch; break;
    case 2: t.door_width_m = kNaN; expected = Fault::kTargetNotFinite; break;
    case 3: t = door(); t.door_stiffness_N_per_m = 1e12; expected = Fault::kTargetBadDoor; break;
    case 4: t = doorWithHingeOffPlane(15.2, 7.5); expected = Fault::kTargetBadDoor; break;
  }
  hwall::sim::ClosedLoop loop(hwall::testing::codeRigLoopConfig());
  for (int i = 0; i < 50; ++i) loop.tick();
  const Eigen::Vector3d p0 = loop.truth().X_BasePanel.translation();
  loop.streamTarget(t);
  double travel_m = 0.0;
  bool acted_on = false;
  for (int i = 0; i < 1000; ++i) {
    loop.tick();
    travel_m = std::max(travel_m, (loop.truth().X_BasePanel.translation() - p0).norm());
    acted_on = acted_on || loop.status().mode != Mode::kIdle;
  }
  EXPECT_EQ(loop.status().fault, expected);
  EXPECT_FALSE(acted_on);
  EXPECT_LT(travel_m, 1e-3);
  EXPECT_NE(std::string(loop.status().target_problem.data()), "");
}

std::string hostileName(const ::testing::TestParamInfo<int>& p) {
  static const char* const kNames[] = {"YawPi", "SampleIndexContradictsYaw", "NanDoorFieldOnAWall", "DoorStiffness1e12", "DoorHingeOffTheSamplesPlane"};
  return kNames[p.param];
}

INSTANTIATE_TEST_SUITE_P(Issue11, HostileTarget, ::testing::Range(0, 5), hostileName);

}  // namespace
