#include "hwall/control/door.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hwall/control/board_trajectory.hpp"
#include "hwall/geometry/angles.hpp"

namespace {

using hwall::control::boardPose;
using hwall::control::DoorModel;
using hwall::control::DoorParams;
using hwall::control::DoorState;
using hwall::control::validateDoorParams;
using hwall::geometry::kPi;

constexpr double kTick_s = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d normalOf(double yaw_rad) { return {std::cos(yaw_rad), std::sin(yaw_rad), 0.0}; }
Eigen::Vector3d tangentOf(double yaw_rad) { return {-std::sin(yaw_rad), std::cos(yaw_rad), 0.0}; }

// A door in front of the robot: closed in the plane through the contact with normal yaw
// closed_yaw_rad, hinge `hinge_side` * 0.35 m along the board's x axis (t), at floor height.
DoorParams door(double closed_yaw_rad = kPi, double hinge_side = 1.0) {
  DoorParams params;
  params.closed_yaw_rad = closed_yaw_rad;
  params.p_BaseContact_m = {0.85, 0.1, 0.35};
  params.p_BaseHinge_m = params.p_BaseContact_m + hinge_side * 0.35 * tangentOf(closed_yaw_rad);
  params.p_BaseHinge_m.z() = -0.84;  // on the floor: only the axis matters
  params.width_m = 0.8;
  params.stiffness_N_per_m = 200.0;
  params.damping_Ns_per_m = 20.0;
  params.virtual_mass_kg = 1.0;
  params.max_angle_rad = 1.2;
  return params;
}

// Every geometry the tests sweep: normals all round, hinge on either side.
std::vector<DoorParams> doors() {
  std::vector<DoorParams> all;
  for (const double yaw : {0.0, 0.4, -0.7, kPi, 2.2, -2.9}) {
    for (const double side : {1.0, -1.0}) {
      all.push_back(door(yaw, side));
    }
  }
  return all;
}

Eigen::Vector3d horizontal(Eigen::Vector3d v) {
  v.z() = 0.0;
  return v;
}

// Kinetic plus spring energy about the equilibrium x_eq = f / k of a constant push f.
double energy(const DoorParams& params, const DoorState& state, double push_N) {
  const double from_equilibrium_m = state.displacement_m - push_N / params.stiffness_N_per_m;
  return 0.5 * params.virtual_mass_kg * state.speed_mps * state.speed_mps +
         0.5 * params.stiffness_N_per_m * from_equilibrium_m * from_equilibrium_m;
}

TEST(DoorGeometry, ClosedPoseIsTheBoardOnTheClosedDoor) {
  for (const DoorParams& params : doors()) {
    const DoorModel model(params);
    EXPECT_TRUE(model.X_BasePanel().isApprox(
        boardPose(params.p_BaseContact_m, params.closed_yaw_rad), 1e-14));
    EXPECT_NEAR(model.radius_m(), 0.35, 1e-12);
    EXPECT_EQ(model.yawAt(0.0), params.closed_yaw_rad);
  }
}

TEST(DoorGeometry, OpeningMovesTheContactAwayFromTheUser) {
  for (const DoorParams& params : doors()) {
    const DoorModel model(params);
    const Eigen::Vector3d n = normalOf(params.closed_yaw_rad);
    const Eigen::Vector3d p0 = model.X_BasePanelAt(0.0).translation();
    const Eigen::Vector3d p1 = model.X_BasePanelAt(1e-6).translation();
    const Eigen::Vector3d direction = (p1 - p0).normalized();
    EXPECT_GT(direction.dot(-n), 1.0 - 1e-9) << "yaw " << params.closed_yaw_rad;
    // The arc length is r * angle.
    EXPECT_NEAR((p1 - p0).norm(), model.radius_m() * 1e-6, 1e-12);
  }
}

TEST(DoorGeometry, TheBoardTurnsRigidlyWithTheLeafAboutTheHinge) {
  for (const DoorParams& params : doors()) {
    const DoorModel model(params);
    const Eigen::Vector3d hinge_axis_point(params.p_BaseHinge_m.x(), params.p_BaseHinge_m.y(), 0.0);
    const Eigen::Isometry3d X_closed = model.X_BasePanelAt(0.0);
    for (const double angle : {0.1, 0.5, 1.0, params.max_angle_rad}) {
      const Eigen::Isometry3d X = model.X_BasePanelAt(angle);
      // Same height, same distance to the hinge axis.
      EXPECT_NEAR(X.translation().z(), params.p_BaseContact_m.z(), 1e-15);
      EXPECT_NEAR(horizontal(X.translation() - hinge_axis_point).norm(), model.radius_m(), 1e-12);
      // The yaw turns by the angle, in the sense the leaf turns.
      const double turn = model.yawAt(angle) - params.closed_yaw_rad;
      EXPECT_NEAR(std::fabs(turn), angle, 1e-15);
      const Eigen::Vector3d r0 = horizontal(X_closed.translation() - hinge_axis_point);
      const Eigen::Vector3d r = horizontal(X.translation() - hinge_axis_point);
      const double leaf_turn = std::atan2(r0.cross(r).z(), r0.dot(r));
      EXPECT_NEAR(leaf_turn, turn, 1e-12);
      // The whole pose is the closed pose turned about the hinge axis.
      Eigen::Isometry3d about_hinge = Eigen::Isometry3d::Identity();
      about_hinge.translate(hinge_axis_point);
      about_hinge.rotate(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()));
      about_hinge.translate(-hinge_axis_point);
      EXPECT_TRUE(X.isApprox(about_hinge * X_closed, 1e-12)) << "angle " << angle;
      EXPECT_TRUE(X.isApprox(boardPose(X.translation(), model.yawAt(angle)), 1e-15));
    }
  }
}

TEST(DoorDynamics, StaticEquilibriumIsForceOverStiffness) {
  for (const double k : {50.0, 200.0, 800.0}) {
    for (const double f : {2.0, 10.0, 25.0}) {
      DoorParams params = door();
      params.stiffness_N_per_m = k;
      params.damping_Ns_per_m = 2.0 * std::sqrt(k * params.virtual_mass_kg);  // critical
      DoorModel model(params);
      if (f / k > model.radius_m() * params.max_angle_rad) {
        continue;  // past the stop: another test
      }
      DoorState state;
      for (int tick = 0; tick < 10000; ++tick) {
        state = model.step(kTick_s, f);
      }
      EXPECT_NEAR(state.displacement_m, f / k, 1e-9) << "k " << k << " f " << f;
      EXPECT_NEAR(state.spring_force_N, f, 1e-7);
      EXPECT_NEAR(state.angle_rad, state.displacement_m / model.radius_m(), 1e-15);
      EXPECT_NEAR(state.speed_mps, 0.0, 1e-9);
    }
  }
}

TEST(DoorDynamics, UndampedSwingHasTheSpringMassPeriod) {
  DoorParams params = door();
  params.damping_Ns_per_m = 0.0;
  params.virtual_mass_kg = 2.0;
  DoorModel model(params);
  // A constant push from rest: x(t) = f/k (1 - cos(w t)), first peak 2 f/k at pi / w.
  const double f = 10.0;
  const double dt = 1e-4;
  double previous = 0.0;
  int tick = 0;
  for (;; ++tick) {
    const double x = model.step(dt, f).displacement_m;
    if (x < previous) {
      break;
    }
    previous = x;
    ASSERT_LT(tick, 100000);
  }
  const double half_period_s = kPi * std::sqrt(params.virtual_mass_kg / params.stiffness_N_per_m);
  EXPECT_NEAR(tick * dt, half_period_s, 0.01 * half_period_s);
  EXPECT_NEAR(previous, 2.0 * f / params.stiffness_N_per_m, 0.01 * 2.0 * f / params.stiffness_N_per_m);
}

TEST(DoorDynamics, StopsAtTheMaximumAngle) {
  DoorModel model(door());
  const double x_max = model.radius_m() * model.params().max_angle_rad;
  DoorState state;
  for (int tick = 0; tick < 5000; ++tick) {
    state = model.step(kTick_s, 500.0);  // f / k = 2.5 m: far past the stop
    ASSERT_LE(state.displacement_m, x_max);
    ASSERT_LE(state.angle_rad, model.params().max_angle_rad);
  }
  EXPECT_EQ(state.displacement_m, x_max);
  EXPECT_EQ(state.speed_mps, 0.0);
  EXPECT_NEAR(state.angle_rad, model.params().max_angle_rad, 1e-15);
  EXPECT_NEAR(state.spring_force_N, model.params().stiffness_N_per_m * x_max, 1e-9);
  // Let go: the spring pulls it off the stop at once.
  state = model.step(kTick_s, 0.0);
  EXPECT_LT(state.displacement_m, x_max);
  EXPECT_LT(state.speed_mps, 0.0);
}

TEST(DoorDynamics, SlamsShutButNotPastClosed) {
  DoorParams params = door();
  params.damping_Ns_per_m = 0.0;  // nothing slows it: it reaches the frame fast
  DoorModel model(params);
  for (int tick = 0; tick < 200; ++tick) {
    model.step(kTick_s, 30.0);
  }
  ASSERT_GT(model.state().displacement_m, 0.1);
  bool closed = false;
  for (int tick = 0; tick < 3000; ++tick) {
    const DoorState& state = model.step(kTick_s, 0.0);
    ASSERT_GE(state.displacement_m, 0.0);
    ASSERT_GE(state.angle_rad, 0.0);
    if (state.displacement_m == 0.0) {
      closed = true;
      EXPECT_GE(state.speed_mps, 0.0);
    }
  }
  EXPECT_TRUE(closed);
  // Closed and nothing pushes: it stays closed, at rest.
  EXPECT_EQ(model.state().displacement_m, 0.0);
  EXPECT_EQ(model.state().speed_mps, 0.0);
}

TEST(DoorDynamics, PullingDoesNothing) {
  DoorModel model(door());
  for (const double f : {-1.0, -20.0, -1e6}) {
    for (int tick = 0; tick < 200; ++tick) {
      const DoorState& state = model.step(kTick_s, f);
      ASSERT_EQ(state.displacement_m, 0.0);
      ASSERT_EQ(state.speed_mps, 0.0);
      ASSERT_EQ(state.angle_rad, 0.0);
    }
  }
  // Partly open, a pull is no push: the door closes as if let go.
  DoorModel pulled(door());
  DoorModel released(door());
  for (int tick = 0; tick < 300; ++tick) {
    pulled.step(kTick_s, 15.0);
    released.step(kTick_s, 15.0);
  }
  ASSERT_GT(pulled.state().displacement_m, 0.05);
  for (int tick = 0; tick < 300; ++tick) {
    const DoorState& pulled_state = pulled.step(kTick_s, -15.0);
    const DoorState& released_state = released.step(kTick_s, 0.0);
    ASSERT_EQ(pulled_state.displacement_m, released_state.displacement_m) << "tick " << tick;
    ASSERT_EQ(pulled_state.speed_mps, released_state.speed_mps) << "tick " << tick;
  }
}

TEST(DoorDynamics, DampingDissipatesEnergy) {
  // Held open at 15 cm by 30 N, then the push drops to 20 N: the door swings about its new
  // rest at 10 cm (never reaching a stop), and its energy about that rest only falls, by at
  // least the damper's work b v^2 dt per tick, and faster with more damping.
  double energy_left[2] = {0.0, 0.0};
  const double dampings[2] = {2.0, 10.0};
  for (int d = 0; d < 2; ++d) {
    DoorParams params = door();
    params.damping_Ns_per_m = dampings[d];
    DoorModel model(params);
    for (int tick = 0; tick < 10000; ++tick) {
      model.step(kTick_s, 30.0);
    }
    const double push_N = 20.0;
    const double start_energy = energy(params, model.state(), push_N);
    ASSERT_NEAR(start_energy, 0.5 * params.stiffness_N_per_m * 0.05 * 0.05, 1e-3);
    double previous = start_energy;
    for (int tick = 0; tick < 300; ++tick) {
      const DoorState& state = model.step(kTick_s, push_N);
      ASSERT_GT(state.displacement_m, 0.0);
      const double now = energy(params, state, push_N);
      const double damper_work = params.damping_Ns_per_m * state.speed_mps * state.speed_mps * kTick_s;
      ASSERT_LE(now, previous - damper_work + 1e-12) << "tick " << tick;
      previous = now;
    }
    energy_left[d] = previous / start_energy;
  }
  EXPECT_GT(energy_left[0], 0.0);
  EXPECT_LT(energy_left[1], energy_left[0]);
}

TEST(DoorDynamics, BadTickChangesNothingAndResetCloses) {
  DoorModel model(door());
  for (int tick = 0; tick < 100; ++tick) {
    model.step(kTick_s, 10.0);
  }
  const DoorState before = model.state();
  ASSERT_GT(before.displacement_m, 0.0);
  for (const double dt : {0.0, -kTick_s, kNaN, kInf}) {
    model.step(dt, 10.0);
  }
  model.step(kTick_s, kNaN);
  model.step(kTick_s, kInf);
  EXPECT_EQ(model.state().displacement_m, before.displacement_m);
  EXPECT_EQ(model.state().speed_mps, before.speed_mps);
  model.reset();
  EXPECT_EQ(model.state().displacement_m, 0.0);
  EXPECT_EQ(model.state().speed_mps, 0.0);
  EXPECT_EQ(model.state().angle_rad, 0.0);
  EXPECT_EQ(model.state().spring_force_N, 0.0);
  EXPECT_TRUE(model.X_BasePanel().isApprox(model.X_BasePanelAt(0.0), 0.0));
}

TEST(DoorDynamics, StateFieldsAgree) {
  DoorModel model(door(0.4, -1.0));
  for (int tick = 0; tick < 300; ++tick) {
    const DoorState& state = model.step(kTick_s, 12.0);
    ASSERT_NEAR(state.angle_rad * model.radius_m(), state.displacement_m, 1e-15);
    ASSERT_NEAR(state.rate_rad_s * model.radius_m(), state.speed_mps, 1e-14);
    ASSERT_EQ(state.spring_force_N, model.params().stiffness_N_per_m * state.displacement_m);
  }
  EXPECT_TRUE(model.X_BasePanel().isApprox(model.X_BasePanelAt(model.state().angle_rad), 0.0));
}

// validateDoorParams: one line per problem, naming the field.
std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin < text.size()) {
    const std::size_t end = text.find('\n', begin);
    out.push_back(text.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (end == std::string::npos) {
      break;
    }
    begin = end + 1;
  }
  return out;
}

TEST(DoorValidation, GoodDoorsPass) {
  for (const DoorParams& params : doors()) {
    EXPECT_EQ(validateDoorParams(params), "");
  }
  DoorParams edge = door();
  edge.stiffness_N_per_m = 0.0;  // a free door
  edge.damping_Ns_per_m = 0.0;
  edge.max_angle_rad = kPi / 2.0;
  EXPECT_EQ(validateDoorParams(edge), "");
  // A redirected door: the board's plane turned by up to half a yaw sample spacing, the hinge
  // not.
  for (const double redirection : {-7.5, 7.5, 14.0}) {
    DoorParams redirected = door();
    redirected.closed_yaw_rad += redirection * kPi / 180.0;
    EXPECT_EQ(validateDoorParams(redirected), "") << redirection;
    // Still opens away from the user, nearly along the normal.
    const DoorModel model(redirected);
    const Eigen::Vector3d start = model.X_BasePanelAt(0.0).translation();
    const Eigen::Vector3d direction = (model.X_BasePanelAt(1e-6).translation() - start).normalized();
    EXPECT_NEAR(direction.dot(-normalOf(redirected.closed_yaw_rad)),
                std::cos(redirection * kPi / 180.0), 1e-6);
  }
}

TEST(DoorValidation, EveryProblemIsOneLineNamingTheField) {
  struct Case {
    const char* what;
    void (*spoil)(DoorParams&);
    const char* field;
  };
  const Case cases[] = {
      {"hinge NaN", [](DoorParams& p) { p.p_BaseHinge_m.x() = kNaN; }, "p_BaseHinge_m"},
      {"contact inf", [](DoorParams& p) { p.p_BaseContact_m.z() = kInf; }, "p_BaseContact_m"},
      {"yaw NaN", [](DoorParams& p) { p.closed_yaw_rad = kNaN; }, "closed_yaw_rad"},
      {"width NaN", [](DoorParams& p) { p.width_m = kNaN; }, "width_m"},
      {"stiffness negative", [](DoorParams& p) { p.stiffness_N_per_m = -1.0; }, "stiffness_N_per_m"},
      {"stiffness NaN", [](DoorParams& p) { p.stiffness_N_per_m = kNaN; }, "stiffness_N_per_m"},
      {"damping negative", [](DoorParams& p) { p.damping_Ns_per_m = -0.5; }, "damping_Ns_per_m"},
      {"damping inf", [](DoorParams& p) { p.damping_Ns_per_m = kInf; }, "damping_Ns_per_m"},
      {"mass zero", [](DoorParams& p) { p.virtual_mass_kg = 0.0; }, "virtual_mass_kg"},
      {"mass negative", [](DoorParams& p) { p.virtual_mass_kg = -1.0; }, "virtual_mass_kg"},
      {"max angle zero", [](DoorParams& p) { p.max_angle_rad = 0.0; }, "max_angle_rad"},
      {"max angle negative", [](DoorParams& p) { p.max_angle_rad = -0.2; }, "max_angle_rad"},
      {"max angle past a quarter turn", [](DoorParams& p) { p.max_angle_rad = kPi / 2.0 + 1e-3; },
       "max_angle_rad"},
      {"max angle NaN", [](DoorParams& p) { p.max_angle_rad = kNaN; }, "max_angle_rad"},
      {"contact beyond the leaf", [](DoorParams& p) { p.width_m = 0.3; }, "width_m"},
      {"contact at the hinge",
       [](DoorParams& p) {
         p.p_BaseHinge_m = p.p_BaseContact_m + 0.04 * tangentOf(p.closed_yaw_rad);
       },
       "p_BaseContact_m"},
      {"hinge off the door plane",  // 16 deg seen from the contact
       [](DoorParams& p) {
         p.p_BaseHinge_m += 0.35 * std::tan(16.0 * kPi / 180.0) * normalOf(p.closed_yaw_rad);
       },
       "p_BaseHinge_m"},
      {"hinge in front of the board",
       [](DoorParams& p) { p.p_BaseHinge_m = p.p_BaseContact_m + 0.3 * normalOf(p.closed_yaw_rad); },
       "p_BaseHinge_m"},
  };
  for (const Case& c : cases) {
    DoorParams params = door();
    c.spoil(params);
    const std::string text = validateDoorParams(params);
    const std::vector<std::string> problems = lines(text);
    ASSERT_EQ(problems.size(), 1u) << c.what << ":\n" << text;
    EXPECT_NE(problems[0].find(c.field), std::string::npos) << c.what << ": " << problems[0];
    try {
      DoorModel model(params);
      ADD_FAILURE() << c.what << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), text);
    }
  }
}

TEST(DoorValidation, SeveralProblemsGiveSeveralLines) {
  DoorParams params = door();
  params.stiffness_N_per_m = -5.0;
  params.virtual_mass_kg = 0.0;
  params.max_angle_rad = 2.0;
  const std::vector<std::string> problems = lines(validateDoorParams(params));
  ASSERT_EQ(problems.size(), 3u);
  EXPECT_NE(problems[0].find("stiffness_N_per_m"), std::string::npos);
  EXPECT_NE(problems[1].find("virtual_mass_kg"), std::string::npos);
  EXPECT_NE(problems[2].find("max_angle_rad"), std::string::npos);
  // The default parameters have the contact on the hinge: not a door.
  EXPECT_NE(validateDoorParams(DoorParams{}).find("from the hinge axis"), std::string::npos);
}

}  // namespace

namespace {

TEST(DoorDynamics, TheCloserLimitsTheClosingSpeedOnly) {
  DoorParams params = door();
  params.damping_Ns_per_m = 0.0;  // the spring alone would slam it shut
  params.max_closing_speed_mps = 0.1;
  DoorModel model(params);
  double fastest_opening_mps = 0.0;
  for (int tick = 0; tick < 300; ++tick) {
    fastest_opening_mps = std::max(fastest_opening_mps, model.step(kTick_s, 60.0).speed_mps);
  }
  EXPECT_GT(fastest_opening_mps, 0.1) << "the closer must not slow the hand's push";
  double slowest_mps = 0.0, fastest_in_latch_zone_mps = 0.0;
  const double x0_m = model.state().displacement_m;
  const double zone_m = 0.1 * 0.1 / (2.0 * params.closing_decel_mps2);  // the latch zone: v^2 / 2a
  ASSERT_GT(x0_m, 2.0 * zone_m);
  int ticks = 0;
  while (model.state().displacement_m > 0.0 && ticks < 100000) {
    const double x_m = model.state().displacement_m;
    slowest_mps = std::min(slowest_mps, model.step(kTick_s, 0.0).speed_mps);
    if (x_m < 0.25 * zone_m) fastest_in_latch_zone_mps = std::min(fastest_in_latch_zone_mps, model.state().speed_mps);
    ++ticks;
  }
  EXPECT_GE(slowest_mps, -0.1 - 1e-12);
  EXPECT_LT(slowest_mps, -0.09) << "the spring still closes it, at the closer's speed";
  // The latch zone: in its last quarter the leaf is at most half the closer's speed
  // (sqrt(2 a x) at x = zone / 4), so it reaches the frame at rest, not with a stop from 0.1 m/s.
  EXPECT_GE(fastest_in_latch_zone_mps, -0.5 * 0.1 - 1e-9);
  // At the closer's speed, then slowing at a over the zone (twice the time the zone takes at v).
  EXPECT_NEAR(ticks * kTick_s, x0_m / 0.1 + zone_m / 0.1, 0.05 * x0_m / 0.1 + 0.05);
  params.max_closing_speed_mps = 0.0;
  EXPECT_NE(validateDoorParams(params).find("max_closing_speed_mps"), std::string::npos);
  params.max_closing_speed_mps = 0.1;
  params.closing_decel_mps2 = 0.0;
  EXPECT_NE(validateDoorParams(params).find("closing_decel_mps2"), std::string::npos);
}

// A tap on the closed door (3 N for 20 ms, then nothing): with impact damping the leaf
// travels much less far and is back in its frame sooner; a long steady push ends where the
// plain door's does, since the extra damping has decayed by then.
TEST(DoorDynamics, ImpactDampingTakesUpATapButNotAPush) {
  DoorParams plain = door();
  plain.damping_Ns_per_m = 5.0;
  plain.impact_damping_Ns_per_m = 0.0;
  DoorParams damped = plain;
  damped.impact_damping_Ns_per_m = 40.0;
  damped.impact_damping_time_s = 0.05;
  auto tapTravel = [](const DoorParams& params) {
    DoorModel model(params);
    double farthest_m = 0.0;
    for (int tick = 0; tick < 500; ++tick) {
      farthest_m = std::max(farthest_m, model.step(kTick_s, tick < 20 ? 3.0 : 0.0).displacement_m);
    }
    return farthest_m;
  };
  const double plain_m = tapTravel(plain);
  const double damped_m = tapTravel(damped);
  EXPECT_GT(plain_m, 1e-3);
  EXPECT_LT(damped_m, 0.6 * plain_m) << "plain " << plain_m << " m, damped " << damped_m << " m";

  DoorModel a(plain), b(damped);
  for (int tick = 0; tick < 3000; ++tick) {
    a.step(kTick_s, 12.0);
    b.step(kTick_s, 12.0);
  }
  const double x_eq_m = 12.0 / plain.stiffness_N_per_m;
  EXPECT_NEAR(a.state().displacement_m, x_eq_m, 2e-5);
  EXPECT_NEAR(b.state().displacement_m, x_eq_m, 2e-5);
  EXPECT_NEAR(b.state().open_time_s, 3.0, 1e-9);

  // The clock restarts each time the door leaves its frame.
  while (b.state().displacement_m > 0.0) b.step(kTick_s, 0.0);
  EXPECT_EQ(b.state().open_time_s, 0.0);

  damped.impact_damping_Ns_per_m = -1.0;
  EXPECT_NE(validateDoorParams(damped).find("impact_damping_Ns_per_m"), std::string::npos);
  damped.impact_damping_Ns_per_m = 40.0;
  damped.impact_damping_time_s = 0.0;
  EXPECT_NE(validateDoorParams(damped).find("impact_damping_time_s"), std::string::npos);
}

}  // namespace

namespace {

// The impedance rendering's reading of the board (door_impedance): the leaf through a point
// of the swing, its rate, and follow()'s stops.
TEST(DoorModel, AngleAndRateThroughTheBoardAreTheLeafsAndFollowStopsAtTheFrame) {
  for (const DoorParams& params : doors()) {
    DoorModel model(params);
    for (const double angle : {0.0, 0.05, 0.4, 1.1}) {
      const Eigen::Vector3d p = model.X_BasePanelAt(angle).translation();
      EXPECT_NEAR(model.angleThrough(p), angle, 1e-12);
      // The leaf's point moving at the rate 0.3 rad/s (numerical derivative of the pose).
      const Eigen::Vector3d v = (model.X_BasePanelAt(angle + 1e-7).translation() - p) / 1e-7 * 0.3;
      EXPECT_NEAR(model.rateThrough(p, v), 0.3, 1e-6);
      // A point off the leaf's radius (a board pressed toward the hinge) reads the same angle.
      const Eigen::Vector3d toward_hinge = horizontal(params.p_BaseHinge_m - p).normalized();
      EXPECT_NEAR(model.angleThrough(p + 0.01 * toward_hinge), angle, 1e-12);
    }
    model.follow(kTick_s, 0.3, 0.2);
    EXPECT_DOUBLE_EQ(model.state().angle_rad, 0.3);
    EXPECT_NEAR(model.state().displacement_m, model.radius_m() * 0.3, 1e-15);
    EXPECT_NEAR(model.lawForce_N(),
                params.stiffness_N_per_m * model.radius_m() * 0.3 + params.damping_Ns_per_m * model.radius_m() * 0.2, 1e-12);
    model.follow(kTick_s, -0.1, -0.5);  // pulled past the frame: shut, not moving into it
    EXPECT_EQ(model.state().angle_rad, 0.0);
    EXPECT_EQ(model.state().rate_rad_s, 0.0);
    EXPECT_EQ(model.state().open_time_s, 0.0);
    model.follow(kTick_s, 2.0, 0.5);  // past the stop
    EXPECT_EQ(model.state().angle_rad, params.max_angle_rad);
    EXPECT_EQ(model.state().rate_rad_s, 0.0);
    const DoorState before = model.state();
    model.follow(kTick_s, kNaN, 0.0);  // a bad reading teaches the door nothing
    model.follow(0.0, 0.2, 0.0);
    EXPECT_EQ(model.state().angle_rad, before.angle_rad);
  }
}

}  // namespace
