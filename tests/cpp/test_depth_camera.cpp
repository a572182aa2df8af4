// The simulated Kinect: exact analytic depths of each primitive (noise off), the axial noise
// statistics at known distances, range limits, dropouts at depth edges and grazing angles,
// the transparent board, seeded reproducibility, and a DART world of the rig with the user.
#include <gtest/gtest.h>

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/simulation/World.hpp>

#include <cmath>
#include <map>

#include "hwall/sim/depth_camera.hpp"
#include "hwall/sim/rig_skeleton.hpp"
#include "hwall/sim/scenario.hpp"
#include "hwall/sim/user.hpp"

namespace {

using hwall::sim::DepthCamera;
using hwall::sim::DepthCameraParams;
using hwall::sim::DepthCloud;
using hwall::sim::RayPrimitive;
using Type = RayPrimitive::Type;

constexpr double kPi = 3.14159265358979323846;

RayPrimitive prim(Type type, const Eigen::Vector3d& half, const Eigen::Vector3d& p_Camera,
                  const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity(), int id = 0) {
  RayPrimitive p;
  p.type = type;
  p.half = half;
  p.X_WorldShape.linear() = R;
  p.X_WorldShape.translation() = p_Camera;
  p.id = id;
  return p;
}

// A wall facing the camera (camera at the world origin looking along +z).
RayPrimitive wallAt(double z_m, int id = 0) {
  return prim(Type::Box, Eigen::Vector3d(20.0, 20.0, 0.05), Eigen::Vector3d(0, 0, z_m + 0.05), Eigen::Matrix3d::Identity(), id);
}

DepthCameraParams exact() {
  DepthCameraParams p;
  p.noise = false;
  return p;
}

int centre(const DepthCamera& cam) { return static_cast<int>(cam.cy()) * cam.params().width + static_cast<int>(cam.cx()); }

TEST(DepthCamera, IntrinsicsFromTheFieldOfView) {
  DepthCamera cam;
  EXPECT_NEAR(2.0 * std::atan(320.0 / cam.fx()) * 180.0 / kPi, 58.5, 1e-9);
  EXPECT_NEAR(2.0 * std::atan(240.0 / cam.fy()) * 180.0 / kPi, 45.6, 1e-9);
  EXPECT_NEAR(cam.sigmaZ(1.0), 0.0012 + 0.0019 * 0.36, 1e-15);
}

TEST(DepthCamera, ExactDepthsOfEachPrimitive) {
  DepthCamera cam(exact(), Eigen::Isometry3d::Identity());
  DepthCloud cloud;
  const Eigen::Matrix3d R_x90 = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  struct Case {
    const char* name;
    RayPrimitive p;
    double z_centre;   // depth at the image centre
    double area_m2;    // silhouette area at depth z_area (pixel count check)
    double z_area;
  };
  const double r = 0.2, h = 0.3;
  const Case cases[] = {
      {"box", prim(Type::Box, Eigen::Vector3d(0.3, 0.2, 0.1), Eigen::Vector3d(0, 0, 2.1)), 2.0, 0.6 * 0.4, 2.0},
      {"sphere", prim(Type::Sphere, Eigen::Vector3d::Constant(r), Eigen::Vector3d(0, 0, 2.0)), 1.8, 0.0, 0.0},
      // Cylinder and capsule lying across the view (axis along camera x after R).
      {"cylinder", prim(Type::Cylinder, Eigen::Vector3d(r, r, h), Eigen::Vector3d(0, 0, 2.0),
                        Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix()),
       1.8, 0.0, 0.0},
      // Cylinder end-on: a disc at z = 2 - h.
      {"cylinder_cap", prim(Type::Cylinder, Eigen::Vector3d(r, r, h), Eigen::Vector3d(0, 0, 2.0)), 2.0 - h,
       kPi * r * r, 2.0 - h},
      {"capsule_end_on", prim(Type::Capsule, Eigen::Vector3d(r, r, h), Eigen::Vector3d(0, 0, 2.0)), 2.0 - h - r, 0.0, 0.0},
      {"capsule_across", prim(Type::Capsule, Eigen::Vector3d(r, r, h), Eigen::Vector3d(0, 0, 2.0), R_x90), 1.8, 0.0, 0.0},
      {"ellipsoid", prim(Type::Ellipsoid, Eigen::Vector3d(0.3, 0.2, 0.1), Eigen::Vector3d(0, 0, 2.0)), 1.9, 0.0, 0.0},
  };
  for (const Case& c : cases) {
    cam.render(std::vector<RayPrimitive>{c.p}, cloud);
    const float z = cam.trueDepth()[centre(cam)];
    // The centre pixel's ray is 0.5 px off the axis: depth off by < 1e-5 m for these shapes.
    EXPECT_NEAR(z, c.z_centre, 2e-5) << c.name;
    EXPECT_NEAR(cloud.points[centre(cam)].z(), c.z_centre, 2e-5) << c.name;
    if (c.area_m2 > 0.0) {
      int hits = 0;
      for (const int id : cam.hitId()) hits += id >= 0;
      const double expected_px = c.area_m2 * cam.fx() * cam.fy() / (c.z_area * c.z_area);
      EXPECT_NEAR(hits, expected_px, 0.02 * expected_px) << c.name;
    }
  }
  // The sphere's silhouette: a disc of angular radius asin(r / d).
  cam.render(std::vector<RayPrimitive>{cases[1].p}, cloud);
  int hits = 0;
  for (const int id : cam.hitId()) hits += id >= 0;
  const double ang = std::asin(r / 2.0);
  EXPECT_NEAR(hits, kPi * std::pow(std::tan(ang), 2) * cam.fx() * cam.fy(), 0.02 * kPi * std::pow(std::tan(ang), 2) * cam.fx() * cam.fy());
  // An infinite plane, e.g. DART's PlaneShape floor: n . x = offset.
  RayPrimitive plane;
  plane.type = Type::Plane;
  plane.half = Eigen::Vector3d(0, 0, 1);
  plane.plane_offset = 2.5;
  cam.render(std::vector<RayPrimitive>{plane}, cloud);
  EXPECT_NEAR(cam.trueDepth()[centre(cam)], 2.5, 1e-6);
}

TEST(DepthCamera, PlaneAtKnownDistanceHasTheModelledNoise) {
  for (const double d : {1.0, 2.0, 3.0}) {
    DepthCameraParams params;
    params.seed = 7;
    DepthCamera cam(params, Eigen::Isometry3d::Identity());
    DepthCloud cloud;
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (int frame = 0; frame < 3; ++frame) {
      cam.render(std::vector<RayPrimitive>{wallAt(d)}, cloud);
      for (const Eigen::Vector3f& p : cloud.points) {
        ASSERT_TRUE(std::isfinite(p.z()));  // a plane facing the camera: no dropouts
        sum += p.z();
        sum2 += static_cast<double>(p.z()) * p.z();
        ++n;
      }
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double sigma = 0.0012 + 0.0019 * (d - 0.4) * (d - 0.4);
    // Mean within 4 standard errors; the std within 1 % (n ~ 9e5: its standard error is 0.08 %).
    EXPECT_NEAR(mean, d, 4.0 * sigma / std::sqrt(n)) << d;
    EXPECT_NEAR(sd, sigma, 0.01 * sigma) << d;
    // Points lie on their pixel's nominal ray: x / z = (u - cx) / fx.
    const Eigen::Vector3f& corner = cloud.at(10, 20);
    EXPECT_NEAR(corner.x() / corner.z(), (10 - cam.cx()) / cam.fx(), 1e-6);
    EXPECT_NEAR(corner.y() / corner.z(), (20 - cam.cy()) / cam.fy(), 1e-6);
  }
}

TEST(DepthCamera, LateralNoiseFraysEdgesByAboutItsSigma) {
  // A vertical edge of a near box against a far wall: with lateral noise, where the edge
  // lands in each row varies; its spread is the lateral sigma (0.8 px).
  DepthCameraParams params;
  params.edge_jump_rel = 1e9;  // keep the edge pixels to see where it falls
  DepthCamera cam(params, Eigen::Isometry3d::Identity());
  DepthCloud cloud;
  const RayPrimitive near_box = prim(Type::Box, Eigen::Vector3d(1.0, 1.0, 0.05), Eigen::Vector3d(1.0, 0, 1.55), Eigen::Matrix3d::Identity(), 1);
  cam.render(std::vector<RayPrimitive>{near_box, wallAt(3.0, 0)}, cloud);
  // The near box covers x < 0 in the camera at z = 1.5: the edge lies at column cx.
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int v = 40; v < 440; ++v) {
    // Per row, the pixels that see the near box: they end at the edge.
    int count = 0;
    for (int u = 300; u < 340; ++u) count += cam.hitId()[v * 640 + u] == 1;
    const double edge = 300 + count - 0.5;  // last near-box pixel + half
    sum += edge;
    sum2 += edge * edge;
    ++n;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, cam.cx(), 0.3);
  // Rounding to whole pixels adds ~0.29 px in quadrature; a column boundary is crossed by the
  // jittered ray of a pixel when |du| exceeds its distance to the edge.
  EXPECT_GT(sd, 0.5);
  EXPECT_LT(sd, 1.2);
}

TEST(DepthCamera, RangeLimits) {
  DepthCamera cam(exact(), Eigen::Isometry3d::Identity());
  DepthCloud cloud;
  for (const double d : {0.7, 4.2}) {
    cam.render(std::vector<RayPrimitive>{wallAt(d)}, cloud);
    EXPECT_EQ(cloud.num_valid, 0) << d;
  }
  cam.render(std::vector<RayPrimitive>{wallAt(0.85)}, cloud);
  EXPECT_EQ(cloud.num_valid, 640 * 480);
  // Something nearer than the minimum range still hides what is behind it.
  const RayPrimitive close = prim(Type::Box, Eigen::Vector3d(0.1, 0.1, 0.01), Eigen::Vector3d(0, 0, 0.5));
  cam.render(std::vector<RayPrimitive>{close, wallAt(2.0)}, cloud);
  EXPECT_FALSE(std::isfinite(cloud.points[centre(cam)].z()));
}

TEST(DepthCamera, DropoutsAtDepthEdgesAndGrazingAngles) {
  DepthCamera cam(exact(), Eigen::Isometry3d::Identity());
  DepthCloud cloud;
  // A box 0.5 m in front of a wall at 2.5 m: its silhouette ring is missing on both sides,
  // its inside and the wall away from it are valid and exact.
  const RayPrimitive box = prim(Type::Box, Eigen::Vector3d(0.3, 0.3, 0.05), Eigen::Vector3d(0, 0, 2.05), Eigen::Matrix3d::Identity(), 1);
  cam.render(std::vector<RayPrimitive>{box, wallAt(2.5, 0)}, cloud);
  int ring_valid = 0, ring = 0, inside_bad = 0;
  for (int v = 1; v < 479; ++v) {
    for (int u = 1; u < 639; ++u) {
      const int i = v * 640 + u;
      const bool on_box = cam.hitId()[i] == 1;
      const bool edge = cam.hitId()[i - 1] != cam.hitId()[i] || cam.hitId()[i + 1] != cam.hitId()[i] ||
                        cam.hitId()[i - 640] != cam.hitId()[i] || cam.hitId()[i + 640] != cam.hitId()[i];
      const bool valid = std::isfinite(cloud.points[i].z());
      if (edge) {
        ++ring;
        ring_valid += valid;
      } else if (!valid || std::abs(cloud.points[i].z() - (on_box ? 2.0f : 2.5f)) > 1e-4f) {
        ++inside_bad;
      }
    }
  }
  EXPECT_GT(ring, 4 * 60);
  EXPECT_EQ(ring_valid, 0);
  EXPECT_EQ(inside_bad, 0);

  // A plane tilted about the camera's y axis: incidence at the centre = tilt.
  for (const double tilt_deg : {60.0, 78.0, 82.0, 88.0}) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(tilt_deg * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    cam.render(std::vector<RayPrimitive>{prim(Type::Box, Eigen::Vector3d(50, 50, 0.01), Eigen::Vector3d(0, 0, 2.0), R)}, cloud);
    const bool valid = std::isfinite(cloud.points[centre(cam)].z());
    EXPECT_EQ(valid, tilt_deg < 80.0) << tilt_deg;
  }
}

TEST(DepthCamera, SeededNoiseIsReproducible) {
  DepthCameraParams params;
  params.seed = 42;
  DepthCamera a(params, Eigen::Isometry3d::Identity()), b(params, Eigen::Isometry3d::Identity());
  DepthCloud ca, cb, ca2;
  const std::vector<RayPrimitive> scene{wallAt(2.0)};
  a.render(scene, ca);
  b.render(scene, cb);
  a.render(scene, ca2);
  int same = 0, same_next = 0;
  for (std::size_t i = 0; i < ca.points.size(); ++i) {
    same += ca.points[i].z() == cb.points[i].z();
    same_next += ca.points[i].z() == ca2.points[i].z();
  }
  EXPECT_EQ(same, static_cast<int>(ca.points.size()));  // same seed, same frame
  EXPECT_LT(same_next, static_cast<int>(ca.points.size()) / 50);  // the next frame differs
  // Consecutive frames' noise is uncorrelated pixel by pixel.
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < ca.points.size(); ++i) {
    const double x = ca.points[i].z() - 2.0, y = ca2.points[i].z() - 2.0;
    sxy += x * y;
    sxx += x * x;
    syy += y * y;
  }
  EXPECT_LT(std::abs(sxy / std::sqrt(sxx * syy)), 0.01);
  b.reseed(43);
  b.render(scene, cb);
  same = 0;
  for (std::size_t i = 0; i < ca.points.size(); ++i) same += ca.points[i].z() == cb.points[i].z();
  EXPECT_LT(same, static_cast<int>(ca.points.size()) / 50);
}

TEST(DepthCamera, SeesTheRigAndTheUserButNotTheBoard) {
  auto world = dart::simulation::World::create("rig");
  world->setTimeStep(1e-3);
  world->addSkeleton(hwall::sim::loadRigSkeleton(std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf"));
  // Floor and a back wall behind the user, as boxes.
  auto room = dart::dynamics::Skeleton::create("room");
  auto addBox = [&](const std::string& name, const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
    auto pair = room->createJointAndBodyNodePair<dart::dynamics::WeldJoint>(nullptr);
    pair.first->setName(name + "_joint");
    pair.second->setName(name);
    pair.second->createShapeNodeWith<dart::dynamics::VisualAspect>(std::make_shared<dart::dynamics::BoxShape>(size));
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = centre;
    pair.first->setTransformFromParentBodyNode(X);
  };
  addBox("floor", Eigen::Vector3d(10, 10, 0.1), Eigen::Vector3d(0, 0, -0.05));
  addBox("wall_back", Eigen::Vector3d(0.1, 10, 3), Eigen::Vector3d(3.5, 0, 1.5));
  world->addSkeleton(room);
  hwall::sim::SimulatedUser user(hwall::sim::parseScenarioString(
      "start: {x_m: 1.5, y_m: 0.0, yaw_deg: 180}\nactions:\n  - stand: {duration_s: 1}\n", "stand"));
  user.addTo(*world);

  std::set<std::string> none;
  const std::vector<RayPrimitive> all = hwall::sim::collectRayPrimitives(*world, none);
  const std::vector<RayPrimitive> visible = hwall::sim::collectRayPrimitives(*world, {"board_link"});
  EXPECT_EQ(all.size(), visible.size() + 1);  // the board is one box

  // The default Kinect pose sees the user's torso and the arm; a camera right behind the
  // board sees the user through it.
  DepthCamera cam(exact());
  DepthCloud cloud;
  cam.render(*world, cloud);
  EXPECT_EQ(cam.skippedShapes(), 0);
  std::map<std::string, int> seen;
  std::vector<std::string> names(all.size());
  {
    // Map ids back to body names (same traversal order as collectRayPrimitives).
    std::size_t k = 0;
    for (std::size_t s = 0; s < world->getNumSkeletons(); ++s) {
      auto skel = world->getSkeleton(s);
      for (std::size_t b = 0; b < skel->getNumBodyNodes(); ++b) {
        for (std::size_t n = 0; n < skel->getBodyNode(b)->getNumShapeNodes(); ++n) {
          if (skel->getBodyNode(b)->getShapeNode(n)->getVisualAspect()) {
            if (skel->getBodyNode(b)->getName() != "board_link") names.at(k) = skel->getBodyNode(b)->getName();
            ++k;
          }
        }
      }
    }
  }
  for (const int id : cam.hitId()) {
    if (id >= 0) ++seen[names.at(id)];
  }
  EXPECT_GT(seen["user_torso"], 1000);
  EXPECT_GT(seen["user_head"], 200);
  EXPECT_GT(seen["floor"], 10000);
  EXPECT_GT(seen["wall_back"], 10000);
  int arm = 0;
  for (const auto& [name, count] : seen) arm += name.rfind("iiwa_link_", 0) == 0 ? count : 0;
  EXPECT_GT(arm, 1000);
  EXPECT_GT(cloud.num_valid, 100000);

  // Looking through the board at the user: the board does not hide the torso.
  Eigen::Isometry3d X_board = world->getSkeleton(0)->getBodyNode("board_link")->getWorldTransform();
  const Eigen::Vector3d eye = X_board.translation() - Eigen::Vector3d(0.3, 0, 0);
  cam.setPose(hwall::sim::cameraLookAt(eye, Eigen::Vector3d(1.5, 0.0, X_board.translation().z())));
  cam.render(*world, cloud);
  const float z_through = cam.trueDepth()[centre(cam)];
  DepthCameraParams see_board = exact();
  see_board.invisible_names.clear();
  DepthCamera opaque(see_board, cam.pose());
  opaque.render(*world, cloud);
  EXPECT_LT(opaque.trueDepth()[centre(cam)], 0.5f);  // it would see the board 0.3 m away
  EXPECT_GT(z_through, 0.8f);                         // the user's body, beyond the board
}

}  // namespace
