// The depth-camera tracker's stages one by one (cpp/core/include/hwall/tracking/stages.hpp),
// on hand-made clouds and on synthetic scenes rendered by the simulated Kinect
// (cpp/testing/hwall/testing/tracking_scene.hpp): the input contract, the crop, the floor,
// the voxels, the robot self-filter (against the URDF posed at the joints), the clusters, the
// user's choice, the hand (with the back-of-hand bias) and the head, and the Kalman filter.
#include <gtest/gtest.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "hwall/model/robot_model.hpp"
#include "hwall/testing/tracking_scene.hpp"
#include "hwall/tracking/kalman.hpp"
#include "hwall/tracking/stages.hpp"

namespace {

using namespace hwall::tracking;
namespace ht = hwall::testing;
namespace hs = hwall::sim;

constexpr double kPi = 3.14159265358979323846;

std::vector<Eigen::Vector3f> nanImage(int w, int h) {
  return std::vector<Eigen::Vector3f>(static_cast<std::size_t>(w) * h, Eigen::Vector3f::Constant(NAN));
}

CloudView viewOf(const std::vector<Eigen::Vector3f>& pts, int w, int h, const std::string& frame = "camera_depth_optical_frame") {
  CloudView v;
  v.data = reinterpret_cast<const unsigned char*>(pts.data());
  v.size_bytes = pts.size() * 12;
  v.width = w;
  v.height = h;
  v.frame_id = frame;
  v.stamp_s = 1.0;
  return v;
}

TEST(TrackingCheckCloud, RejectsEachBadInputWithItsReason) {
  TrackerParams p;
  std::string why;
  std::vector<Eigen::Vector3f> good = nanImage(640, 480);
  good[1000] = Eigen::Vector3f(0.1f, 0.2f, 2.0f);
  std::size_t valid = 0;
  EXPECT_EQ(checkCloud(viewOf(good, 640, 480), p, why, &valid), TrackResult::kTracked);
  EXPECT_EQ(valid, 1u);

  std::vector<Eigen::Vector3f> none;
  EXPECT_EQ(checkCloud(viewOf(none, 0, 0), p, why), TrackResult::kEmptyCloud);
  EXPECT_NE(why.find("empty"), std::string::npos);
  const std::vector<Eigen::Vector3f> nans = nanImage(640, 480);
  EXPECT_EQ(checkCloud(viewOf(nans, 640, 480), p, why), TrackResult::kAllInvalid);
  EXPECT_NE(why.find("NaN"), std::string::npos);
  EXPECT_EQ(checkCloud(viewOf(good, 640 * 480, 1), p, why), TrackResult::kUnorganised);
  EXPECT_NE(why.find("organised"), std::string::npos);
  std::vector<Eigen::Vector3f> small = nanImage(320, 240);
  small[5] = Eigen::Vector3f(0, 0, 1);
  EXPECT_EQ(checkCloud(viewOf(small, 320, 240), p, why), TrackResult::kWrongSize);
  EXPECT_NE(why.find("expected 640 x 480"), std::string::npos);
  CloudView short_buffer = viewOf(good, 640, 480);
  short_buffer.size_bytes /= 2;
  EXPECT_EQ(checkCloud(short_buffer, p, why), TrackResult::kWrongSize);
  EXPECT_EQ(checkCloud(viewOf(good, 640, 480, "camera_link"), p, why), TrackResult::kWrongFrame);
  EXPECT_NE(why.find("camera_link"), std::string::npos);
  EXPECT_NE(why.find("camera_depth_optical_frame"), std::string::npos);
}

TEST(TrackingCrop, KeepsExactlyThePointsInTheVolumeInTheBaseFrame) {
  // A camera 2 m up, rotated; points on a grid in the base frame, mapped into the camera frame.
  const Eigen::Isometry3d X_BaseCamera = hs::cameraLookAt(Eigen::Vector3d(-0.5, 0.4, 1.2), Eigen::Vector3d(1.5, 0.0, 0.2));
  UserVolume volume;
  volume.min_m = Eigen::Vector3f(0.5f, -0.5f, -0.5f);
  volume.max_m = Eigen::Vector3f(2.0f, 0.5f, 1.0f);
  std::vector<Eigen::Vector3f> pts = nanImage(40, 30);
  std::size_t inside = 0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0.0, 2.5), uy(-1.0, 1.0), uz(-1.0, 1.5);
  std::vector<Eigen::Vector3d> truth(pts.size());
  for (std::size_t i = 0; i < pts.size(); i += 2) {  // every other pixel has no return
    truth[i] = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    pts[i] = (X_BaseCamera.inverse() * truth[i]).cast<float>();
    inside += volume.contains(truth[i].cast<float>()) ? 1 : 0;
  }
  Cloud out;
  std::vector<int> pixels;
  cropToUserVolume(viewOf(pts, 40, 30), X_BaseCamera, volume, out, &pixels);
  ASSERT_EQ(out.size(), inside);
  ASSERT_GT(inside, 50u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_LT((out.points[k].getVector3fMap().cast<double>() - truth[static_cast<std::size_t>(pixels[k])]).norm(), 1e-5);
    EXPECT_TRUE(volume.contains(out.points[k].getVector3fMap()));
  }
}

TEST(TrackingFloor, RansacFindsATiltedFloorAndRemovesItButNotWhatStandsOnIt) {
  // Floor 0.84 m below the base, tilted 3 deg about y (a camera extrinsic error), a box on it.
  const double tilt = 3.0 * kPi / 180.0;
  const Eigen::Vector3f n(static_cast<float>(-std::sin(tilt)), 0.0f, static_cast<float>(std::cos(tilt)));
  Cloud cloud;
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  for (float x = 0.5f; x < 3.0f; x += 0.02f)
    for (float y = -1.0f; y < 1.0f; y += 0.02f) {
      const float z = (-0.84f - n.x() * x) / n.z();  // n . p = -0.84
      cloud.points.emplace_back(x, y, z + noise(rng));
    }
  const std::size_t floor_points = cloud.size();
  for (float x = 1.5f; x < 1.7f; x += 0.01f)
    for (float z = -0.7f; z < 0.5f; z += 0.01f) cloud.points.emplace_back(x, 0.0f, z);
  const std::size_t box_points = cloud.size() - floor_points;
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  TrackerParams p;
  const std::optional<FloorPlane> floor = fitFloor(cloud, p);
  ASSERT_TRUE(floor);
  EXPECT_LT(std::acos(std::min(1.0f, floor->n.dot(n))), 0.3 * kPi / 180.0);
  EXPECT_NEAR(floor->d, -0.84f, 0.003f);
  removeFloor(*floor, p.floor_distance_m, cloud);
  // The floor goes; the box's points above 5 cm stay (its lowest 5 cm go with the floor).
  EXPECT_GE(cloud.size(), static_cast<std::size_t>(0.95 * box_points * (1.2 - 0.06) / 1.2));
  EXPECT_LE(cloud.size(), box_points);
  // Too few candidates: no floor rather than a wrong one.
  Cloud few;
  few.points.assign(cloud.points.begin(), cloud.points.begin() + 10);
  EXPECT_FALSE(fitFloor(few, p));
}

TEST(TrackingVoxels, OneCentroidPerOccupiedVoxel) {
  Cloud cloud;
  for (float x = 0.0005f; x < 0.1f; x += 0.002f)
    for (float y = 0.0005f; y < 0.1f; y += 0.002f) cloud.points.emplace_back(1.0f + x, y, 0.3f);
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  Cloud out;
  downsampleVoxels(cloud, 0.01, out);
  EXPECT_GE(out.size(), 100u);
  EXPECT_LE(out.size(), 121u);  // 10 x 10 voxels, 11 x 11 if the grid's origin splits them
  Eigen::Vector3d mean_in = Eigen::Vector3d::Zero(), mean_out = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) mean_in += p.getVector3fMap().cast<double>();
  for (const auto& p : out.points) mean_out += p.getVector3fMap().cast<double>();
  EXPECT_LT((mean_in / cloud.size() - mean_out / out.size()).norm(), 0.003);
}

// The voxels' centroids sorted by their voxel (a centroid lies in its voxel), for comparing
// two downsamplings.
std::vector<Eigen::Vector3f> sortedPoints(const Cloud& c, float voxel_m) {
  std::vector<std::pair<std::uint64_t, Eigen::Vector3f>> keyed;
  for (const auto& p : c.points) keyed.emplace_back(detail::cellKey(p.getVector3fMap(), 1.0f / voxel_m), p.getVector3fMap());
  std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3f> out;
  for (const auto& k : keyed) out.push_back(k.second);
  return out;
}

// The one-pass crop, floor and voxels the tracker runs give the voxels of the three stages
// in turn, and downsampleVoxels gives PCL VoxelGrid's: on a person in front of the robot seen
// by the simulated Kinect (noise on).
TEST(TrackingVoxels, TheOnePassCropFloorAndVoxelsAreTheStagesInTurnAndPclsVoxelGrid) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  std::vector<hs::RayPrimitive> prims;
  ht::addFloor(prims);
  ht::addRobot(robot, ht::homeJoints(), prims);
  ht::addPerson(ht::PersonSpec{}, prims);
  hs::DepthCamera camera;
  hs::DepthCloud frame;
  camera.render(prims, frame);
  TrackerParams p;
  const UserVolume volume = UserVolume::fromParams(p);
  const CloudView view = ht::viewOf(frame, 0.0);
  Cloud cropped;
  cropToUserVolume(view, ht::X_BaseCamera(camera), volume, cropped);
  const std::optional<FloorPlane> floor = fitFloor(cropped, p);
  ASSERT_TRUE(floor);
  const std::size_t in_volume = cropped.size();
  removeFloor(*floor, p.floor_distance_m, cropped);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(Cloud::ConstPtr(&cropped, [](const Cloud*) {}));
  grid.setLeafSize(0.012f, 0.012f, 0.012f);
  Cloud pcl_voxels, ours, one_pass;
  grid.filter(pcl_voxels);
  downsampleVoxels(cropped, 0.012, ours);
  VoxelAccumulator acc;
  std::size_t counted = 0;
  const std::size_t kept = cropFloorVoxels(view, ht::X_BaseCamera(camera), volume, floor, p.floor_distance_m, 0.012, acc, &counted);
  acc.centroids(one_pass);
  EXPECT_EQ(counted, in_volume);
  EXPECT_EQ(kept, cropped.size());
  ASSERT_GT(pcl_voxels.size(), 3000u);
  const std::vector<Eigen::Vector3f> a = sortedPoints(pcl_voxels, 0.012f), b = sortedPoints(ours, 0.012f),
                                     c = sortedPoints(one_pass, 0.012f);
  ASSERT_EQ(b.size(), a.size());
  ASSERT_EQ(c.size(), a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_LT((a[k] - b[k]).norm(), 1e-5f) << k;
    EXPECT_LT((a[k] - c[k]).norm(), 1e-5f) << k;
  }
  // Without a floor, the one pass keeps every point of the volume.
  EXPECT_EQ(cropFloorVoxels(view, ht::X_BaseCamera(camera), volume, std::nullopt, p.floor_distance_m, 0.012, acc), in_volume);
}

TEST(TrackingRobotShapes, PosesTheUrdfsLinksAsTheControllersModel) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(ht::rigUrdfPath());
  hwall::model::RobotData data(model);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) q[j] = u(rng);
    const Eigen::Isometry3d a = robot.linkPose(q, "panel");
    const Eigen::Isometry3d b = hwall::model::forwardKinematics(model, data, q);
    EXPECT_LT((a.matrix() - b.matrix()).norm(), 1e-9);
  }
  // The cart (off the base -> panel chain) is below the base.
  EXPECT_NEAR(robot.linkPose(ht::homeJoints(), "cart").translation().z(), -0.84, 1e-12);
  int carts = 0, boards = 0;
  for (const CollisionShape& s : robot.shapes()) {
    carts += s.link == "cart" ? 1 : 0;
    boards += s.link == "board_link" ? 1 : 0;
  }
  EXPECT_EQ(carts, 1);
  EXPECT_EQ(boards, 1);
  EXPECT_GE(robot.shapes().size(), 20u);
}

TEST(TrackingRobotShapes, RefusesWhatItCannotPose) {
  const std::string head = "<robot name='r'><link name='iiwa_link_0'/><link name='a'>";
  const std::string joint =
      "<joint name='j' type='revolute'><parent link='iiwa_link_0'/><child link='a'/><axis xyz='0 0 1'/>"
      "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>";
  try {
    RobotShapes::fromUrdfString(head + "<collision><geometry><mesh filename='x.stl'/></geometry></collision></link>" + joint,
                                {"j"});
    FAIL() << "a mesh was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh"), std::string::npos) << e.what();
  }
  try {
    RobotShapes::fromUrdfString(head + "</link>" + joint, {"other"});
    FAIL() << "an unknown joint was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'j'"), std::string::npos) << e.what();
  }
  const RobotShapes ok = RobotShapes::fromUrdfString(head + "</link>" + joint, {"j"});
  EXPECT_THROW(ok.linkPose(Eigen::VectorXd::Zero(2), "a"), std::invalid_argument);
}

// The camera's view of the robot at q (and optionally more primitives), cropped to a big volume.
struct RobotView {
  Cloud cloud;
  std::size_t robot_points = 0;
};

TEST(TrackingSelfFilter, RemovesTheArmSeenByTheCameraAndKeepsWhatIsBesideIt) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  TrackerParams p;
  std::vector<Eigen::VectorXd> poses{ht::homeJoints()};
  Eigen::VectorXd q(7);
  q << 0.4, 0.9, -0.3, -1.2, 0.5, 0.8, 0.2;
  poses.push_back(q);
  for (const bool noise : {false, true}) {
    for (const Eigen::VectorXd& qj : poses) {
      std::vector<hs::RayPrimitive> prims;
      ht::addRobot(robot, qj, prims);
      // A 6 cm box near the flange, 5 cm clear of every padded shape and seen by the camera:
      // not the robot.
      std::vector<PosedShape> wide;
      robot.pose(qj, p.self_filter_padding_m + 0.05, wide);
      const Eigen::Vector3d flange = robot.linkPose(qj, "iiwa_link_7").translation();
      hs::DepthCameraParams cp;
      cp.noise = noise;
      hs::DepthCamera camera(cp);
      hs::DepthCloud frame;
      Cloud cloud;
      std::vector<int> pixels;
      std::size_t robot_points = 0, box_points = 0;
      for (const Eigen::Vector3d& offset : {Eigen::Vector3d(0, 0, 0.25), Eigen::Vector3d(0, 0.25, 0), Eigen::Vector3d(0, -0.25, 0),
                                            Eigen::Vector3d(0, 0, -0.25), Eigen::Vector3d(0.25, 0, 0), Eigen::Vector3d(0, 0.35, 0.2),
                                            Eigen::Vector3d(0, -0.35, 0.2)}) {
        bool clear = true;
        for (int corner = 0; corner < 8 && clear; ++corner) {
          const Eigen::Vector3d c = flange + offset + 0.03 * Eigen::Vector3d(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
          for (const PosedShape& s : wide) clear = clear && !s.contains(c.cast<float>());
        }
        if (!clear) continue;
        std::vector<hs::RayPrimitive> with_box = prims;
        Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
        X_box.translation() = ht::X_WorldBase() * (flange + offset);
        with_box.push_back(ht::primitive(hs::RayPrimitive::Type::Box, Eigen::Vector3d::Constant(0.03), X_box, 7));
        camera.render(with_box, frame);
        UserVolume everything;
        everything.min_m = Eigen::Vector3f::Constant(-5.0f);
        everything.max_m = Eigen::Vector3f::Constant(5.0f);
        cropToUserVolume(ht::viewOf(frame, 0.0), ht::X_BaseCamera(camera), everything, cloud, &pixels);
        robot_points = box_points = 0;
        for (int i : pixels) {
          robot_points += camera.hitId()[static_cast<std::size_t>(i)] == ht::kRobot ? 1 : 0;
          box_points += camera.hitId()[static_cast<std::size_t>(i)] == 7 ? 1 : 0;
        }
        if (box_points > 50) break;
      }
      ASSERT_GT(robot_points, 2000u);
      ASSERT_GT(box_points, 50u);
      std::vector<PosedShape> shapes;
      robot.pose(qj, p.self_filter_padding_m, shapes);
      const std::size_t removed = removeRobotPoints(shapes, robot.frontOfBoard(qj, p.board_front_margin_m), cloud);
      EXPECT_GE(removed, static_cast<std::size_t>(0.995 * robot_points)) << "noise " << noise;
      EXPECT_GE(cloud.size(), static_cast<std::size_t>(0.99 * box_points)) << "noise " << noise;
      EXPECT_LE(cloud.size(), box_points + robot_points / 200) << "noise " << noise;
    }
  }
}

TEST(TrackingSelfFilter, APalmOnTheBoardIsNotTheRobot) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  TrackerParams p;
  const Eigen::VectorXd q = ht::homeJoints();
  const Eigen::Isometry3d X_BasePanel = robot.linkPose(q, "panel");
  std::vector<PosedShape> shapes;
  robot.pose(q, p.self_filter_padding_m, shapes);
  Cloud cloud;
  // Points on the board's user side, 0 to 25 mm in front of its face (the palm on it), and
  // points of the tool behind it.
  for (double dz = 0.0; dz <= 0.025; dz += 0.005)
    cloud.points.emplace_back(pcl::PointXYZ(0, 0, 0));
  std::size_t k = 0;
  for (double dz = 0.0; dz <= 0.025; dz += 0.005) {
    const Eigen::Vector3f pt = (X_BasePanel * Eigen::Vector3d(0.01, 0.02, dz)).cast<float>();
    cloud.points[k++] = pcl::PointXYZ(pt.x(), pt.y(), pt.z());
  }
  const Eigen::Vector3f tool = (X_BasePanel * Eigen::Vector3d(0.0, 0.031, -0.05)).cast<float>();
  cloud.points.emplace_back(tool.x(), tool.y(), tool.z());
  const std::size_t removed = removeRobotPoints(shapes, robot.frontOfBoard(q, p.board_front_margin_m), cloud);
  EXPECT_EQ(removed, 1u);
  EXPECT_EQ(cloud.size(), k);
  // Without the board's prism the same palm points would be taken for the board and the tool.
  Cloud again;
  for (double dz = 0.0; dz <= 0.025; dz += 0.005) {
    const Eigen::Vector3f pt = (X_BasePanel * Eigen::Vector3d(0.01, 0.02, dz)).cast<float>();
    again.points.emplace_back(pt.x(), pt.y(), pt.z());
  }
  EXPECT_EQ(removeRobotPoints(shapes, std::nullopt, again), k);
}

Cloud boxCloud(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float step) {
  Cloud c;
  for (float x = lo.x(); x <= hi.x(); x += step)
    for (float y = lo.y(); y <= hi.y(); y += step)
      for (float z = lo.z(); z <= hi.z(); z += step) c.points.emplace_back(x, y, z);
  return c;
}

void append(Cloud& a, const Cloud& b) {
  a.points.insert(a.points.end(), b.points.begin(), b.points.end());
  a.width = static_cast<std::uint32_t>(a.size());
  a.height = 1;
}

TEST(TrackingClusters, SeparatesObjectsFartherApartThanTheTolerance) {
  Cloud cloud;
  append(cloud, boxCloud({1.0f, 0.0f, 0.0f}, {1.2f, 0.2f, 0.2f}, 0.02f));
  append(cloud, boxCloud({1.3f, 0.0f, 0.0f}, {1.4f, 0.1f, 0.1f}, 0.02f));   // 10 cm away
  append(cloud, boxCloud({2.0f, 0.0f, 0.0f}, {2.02f, 0.02f, 0.02f}, 0.02f));  // 8 points: below min
  const std::vector<ClusterInfo> clusters = clusterPoints(cloud, 0.04, 20);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_EQ(clusters[0].indices.size(), 11u * 11u * 11u);
  EXPECT_EQ(clusters[1].indices.size(), 6u * 6u * 6u);
  EXPECT_NEAR(clusters[0].centroid.x(), 1.1f, 1e-3f);
  EXPECT_NEAR(clusters[0].height_m(), 0.2f, 1e-3f);
}

// The clusters are single-linkage components at the tolerance, exactly PCL
// EuclideanClusterExtraction's partition: random blobs and chains, some joined by a bridge of
// points just under the tolerance apart, some split by a gap just over it.
TEST(TrackingClusters, ThePartitionOfPclsEuclideanClusterExtraction) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Cloud cloud;
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int blob = 0; blob < 12; ++blob) {
      const Eigen::Vector3f centre(1.5f * u(rng), 1.5f * u(rng), 0.8f * u(rng));
      const float r = 0.03f + 0.1f * std::abs(u(rng));
      const int count = 30 + static_cast<int>(200 * std::abs(u(rng)));
      for (int k = 0; k < count; ++k)
        cloud.points.emplace_back(centre.x() + r * u(rng), centre.y() + r * u(rng), centre.z() + r * u(rng));
    }
    // Chains of points spaced just under and just over the tolerance.
    for (const float step : {0.038f, 0.042f}) {
      const Eigen::Vector3f a(u(rng), u(rng), u(rng)), dir = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
      for (int k = 0; k < 40; ++k) cloud.points.emplace_back(a.x() + k * step * dir.x(), a.y() + k * step * dir.y(), a.z() + k * step * dir.z());
    }
    cloud.width = static_cast<std::uint32_t>(cloud.size());
    cloud.height = 1;
    const double tol = 0.04;
    const int min_points = trial % 2 == 0 ? 1 : 20;
    const std::vector<ClusterInfo> ours = clusterPoints(cloud, tol, min_points);
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    const Cloud::ConstPtr input(&cloud, [](const Cloud*) {});
    tree->setInputCloud(input);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(tol);
    ec.setMinClusterSize(min_points);
    ec.setMaxClusterSize(std::numeric_limits<int>::max());
    ec.setSearchMethod(tree);
    ec.setInputCloud(input);
    std::vector<pcl::PointIndices> theirs;
    ec.extract(theirs);
    ASSERT_EQ(ours.size(), theirs.size()) << "trial " << trial;
    // Same sets: each of ours, sorted, is one of theirs.
    std::vector<std::vector<int>> a, b;
    for (const ClusterInfo& c : ours) a.push_back(c.indices);
    for (const pcl::PointIndices& c : theirs) b.push_back(c.indices);
    for (auto& v : a) std::sort(v.begin(), v.end());
    for (auto& v : b) std::sort(v.begin(), v.end());
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    EXPECT_EQ(a, b) << "trial " << trial;
    for (std::size_t k = 1; k < ours.size(); ++k) EXPECT_GE(ours[k - 1].indices.size(), ours[k].indices.size());
  }
}

TEST(TrackingChooseUser, OnePersonIsTheUserTwoAreRefusedAndAStrangerIsNotTheTrack) {
  TrackerParams p;
  Cloud cloud;
  append(cloud, boxCloud({1.5f, -0.2f, -0.8f}, {1.7f, 0.2f, 1.0f}, 0.03f));  // a person, 1.8 m tall
  append(cloud, boxCloud({1.2f, -0.1f, 0.3f}, {1.26f, 0.0f, 0.36f}, 0.02f)); // a hand cut off from it
  std::vector<ClusterInfo> clusters = clusterPoints(cloud, p.cluster_tolerance_m, p.cluster_min_points);
  std::vector<int> user;
  std::string why;
  ASSERT_EQ(chooseUser(cloud, clusters, p, std::nullopt, user, why), TrackResult::kTracked) << why;
  EXPECT_EQ(user.size(), cloud.size());  // the cut-off hand joined the user
  // A track 2 m away: this person is someone else.
  EXPECT_EQ(chooseUser(cloud, clusters, p, Eigen::Vector3f(1.6f, 2.0f, 1.0f), user, why), TrackResult::kNoUser);
  EXPECT_NE(why.find("not the user"), std::string::npos) << why;
  // A second person.
  append(cloud, boxCloud({1.5f, 0.8f, -0.8f}, {1.7f, 1.2f, 0.9f}, 0.03f));
  clusters = clusterPoints(cloud, p.cluster_tolerance_m, p.cluster_min_points);
  EXPECT_EQ(chooseUser(cloud, clusters, p, std::nullopt, user, why), TrackResult::kTwoPeople);
  EXPECT_NE(why.find("2 people"), std::string::npos) << why;
  // Nobody: only a small object.
  Cloud small = boxCloud({1.0f, 0.0f, 0.0f}, {1.2f, 0.2f, 0.2f}, 0.02f);
  clusters = clusterPoints(small, p.cluster_tolerance_m, p.cluster_min_points);
  EXPECT_EQ(chooseUser(small, clusters, p, std::nullopt, user, why), TrackResult::kNoUser);
  EXPECT_NE(why.find("no person"), std::string::npos) << why;
}

// The pipeline up to the user's points on a rendered synthetic person.
struct UserView {
  Cloud voxels;
  std::vector<int> user;
  Eigen::Vector3f p_BaseCamera;
};
UserView userOf(const hs::DepthCamera& camera, const hs::DepthCloud& frame, const TrackerParams& p) {
  UserView v;
  Cloud cropped;
  cropToUserVolume(ht::viewOf(frame, 0.0), ht::X_BaseCamera(camera), UserVolume::fromParams(p), cropped);
  const std::optional<FloorPlane> floor = fitFloor(cropped, p);
  EXPECT_TRUE(floor);
  if (floor) removeFloor(*floor, p.floor_distance_m, cropped);
  downsampleVoxels(cropped, p.voxel_m, v.voxels);
  const std::vector<ClusterInfo> clusters = clusterPoints(v.voxels, p.cluster_tolerance_m, p.cluster_min_points);
  std::string why;
  EXPECT_EQ(chooseUser(v.voxels, clusters, p, std::nullopt, v.user, why), TrackResult::kTracked) << why;
  v.p_BaseCamera = ht::X_BaseCamera(camera).translation().cast<float>();
  return v;
}

// Seen from behind the robot, the arm in front of the user cuts the user's cluster in two
// person-like parts (each over a metre tall here): one person, not two; and the cart hides
// a short user's legs: the 0.7 m of upper body the camera sees is a person.
TEST(TrackingChooseUser, AUserCutInTwoByTheArmIsOnePersonAndAShortUsersUpperBodyIsAPerson) {
  TrackerParams p;
  Cloud cloud;
  append(cloud, boxCloud({1.5f, -0.2f, -0.8f}, {1.7f, 0.2f, 0.15f}, 0.03f));  // below the arm's shadow
  append(cloud, boxCloud({1.5f, -0.2f, 0.3f}, {1.7f, 0.2f, 1.25f}, 0.03f));   // above it
  std::vector<ClusterInfo> clusters = clusterPoints(cloud, p.cluster_tolerance_m, p.cluster_min_points);
  ASSERT_EQ(clusters.size(), 2u);
  std::vector<int> user;
  std::string why;
  ASSERT_EQ(chooseUser(cloud, clusters, p, std::nullopt, user, why), TrackResult::kTracked) << why;
  EXPECT_EQ(user.size(), cloud.size());
  TrackerParams every_cluster_a_person = p;  // the rule before: each person-like cluster is a person
  every_cluster_a_person.person_separation_m = 0.0;
  EXPECT_EQ(chooseUser(cloud, clusters, every_cluster_a_person, std::nullopt, user, why), TrackResult::kTwoPeople);
  // Two people 0.4 m apart stay two.
  Cloud two = boxCloud({1.5f, -0.2f, -0.8f}, {1.7f, 0.2f, 1.0f}, 0.03f);
  append(two, boxCloud({1.5f, 0.6f, -0.8f}, {1.7f, 1.0f, 1.0f}, 0.03f));
  clusters = clusterPoints(two, p.cluster_tolerance_m, p.cluster_min_points);
  EXPECT_EQ(chooseUser(two, clusters, p, std::nullopt, user, why), TrackResult::kTwoPeople) << why;
  // A short user's head and torso, the legs hidden: 0.7 m tall.
  Cloud upper = boxCloud({1.5f, -0.2f, 0.0f}, {1.7f, 0.2f, 0.7f}, 0.03f);
  clusters = clusterPoints(upper, p.cluster_tolerance_m, p.cluster_min_points);
  EXPECT_EQ(chooseUser(upper, clusters, p, std::nullopt, user, why), TrackResult::kTracked) << why;
  TrackerParams before = p;
  before.person_min_height_m = 0.9;  // the default before
  EXPECT_EQ(chooseUser(upper, clusters, before, std::nullopt, user, why), TrackResult::kNoUser);
}

// At the board the hand is the user's extremity toward the board's face: here the board is
// reached sideways, the elbow lies nearer the robot's axis than the palm, and the extremity
// toward the axis (the rule away from the board) would be the elbow.
TEST(TrackingHandAndHead, AtTheBoardTheHandIsTheExtremityTowardItsFace) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  TrackerParams p;
  const Eigen::VectorXd q = ht::homeJoints();
  const Eigen::Isometry3f X_BasePanel = robot.linkPose(q, "panel").cast<float>();
  const std::optional<FrontOfBoard> board = robot.frontOfBoard(q, p.board_front_margin_m);
  ASSERT_TRUE(board);
  Eigen::Vector3f n = X_BasePanel.linear().col(2);  // out of the face, toward the user
  const Eigen::Vector3f n_h = Eigen::Vector3f(n.x(), n.y(), 0.0f).normalized();
  const Eigen::Vector3f p_palm = X_BasePanel * Eigen::Vector3f(0.0f, 0.0f, 0.004f);
  const Eigen::Vector3f side = Eigen::Vector3f::UnitZ().cross(n_h);  // horizontal, along the face
  // The user stands off to the side of the board.
  const Eigen::Vector3f head = p_palm + 0.45f * n_h + 0.6f * side + Eigen::Vector3f(0.0f, 0.0f, 0.35f);
  const Eigen::Vector3f d = Eigen::Vector3f(-head.x(), -head.y(), 0.0f).normalized();  // toward the axis
  const float l = side.dot(d) < 0.0f ? -1.0f : 1.0f;  // along the face toward the axis
  ASSERT_GT(std::abs(side.dot(d)), 0.2f);
  Cloud cloud;
  for (float x = -0.04f; x <= 0.0401f; x += 0.01f)  // the palm on the face (8 x 10 cm)
    for (float y = -0.05f; y <= 0.0501f; y += 0.01f) {
      const Eigen::Vector3f pt = X_BasePanel * Eigen::Vector3f(x, y, 0.004f);
      cloud.points.emplace_back(pt.x(), pt.y(), pt.z());
    }
  // The forearm from the wrist (behind the palm's lower edge) to an elbow 0.12 m further from
  // the face and ahead of the palm toward the axis.
  const Eigen::Vector3f wrist = X_BasePanel * Eigen::Vector3f(0.0f, -0.06f, 0.05f);
  const float c = (0.1f - 0.12f * n_h.dot(d)) / std::abs(side.dot(d));
  const Eigen::Vector3f elbow = wrist + 0.12f * n_h + c * l * side - Eigen::Vector3f(0.0f, 0.0f, 0.1f);
  for (float t = 0.0f; t <= 1.0f; t += 0.02f)
    for (float o = -0.02f; o <= 0.0201f; o += 0.01f) {
      const Eigen::Vector3f pt = wrist + t * (elbow - wrist) + Eigen::Vector3f(0.0f, 0.0f, o);
      cloud.points.emplace_back(pt.x(), pt.y(), pt.z());
    }
  const Eigen::Vector3f top = head;
  cloud.points.emplace_back(top.x(), top.y(), top.z());
  std::vector<int> user(cloud.size());
  std::iota(user.begin(), user.end(), 0);
  ASSERT_GT((elbow - top).dot(d), (p_palm - top).dot(d) + 0.05f);  // the elbow is the extremity toward the axis
  const Eigen::Vector3f camera = X_BasePanel * Eigen::Vector3f(0.0f, 0.0f, -2.0f);  // behind the robot
  HandMeasurement hand;
  std::string why;
  ASSERT_EQ(findHand(cloud, user, top, camera, p, hand, why, board), TrackResult::kTracked) << why;
  EXPECT_TRUE(hand.at_board);
  // The palm is measured on the face: at its level along the normal, over the palm's area.
  const Eigen::Vector3f on_panel = X_BasePanel.inverse() * hand.p_BasePalm_m;
  EXPECT_NEAR(on_panel.z(), 0.004f, 0.01f) << on_panel.transpose();
  EXPECT_LT(on_panel.head<2>().norm(), 0.08f) << on_panel.transpose();
  HandMeasurement toward_axis;
  const TrackResult r = findHand(cloud, user, top, camera, p, toward_axis, why);
  EXPECT_FALSE(r == TrackResult::kTracked && (toward_axis.p_BasePalm_m - p_palm).norm() < 0.05f)
      << toward_axis.p_BasePalm_m.transpose();
}

TEST(TrackingHandAndHead, FindsThePalmFaceNormalAndHeadOfASyntheticPerson) {
  TrackerParams p;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(1.3, 1.8), uy(-0.4, 0.4), uh(1.55, 1.95), uyaw(-0.5, 0.5), uz(0.0, 1.0);
  double palm_sq = 0, head_sq = 0, normal_deg_max = 0;
  const int trials = 12;
  for (int t = 0; t < trials; ++t) {
    ht::PersonSpec s;
    s.p_WorldPelvis_m = Eigen::Vector2d(ux(rng), uy(rng));
    s.height_m = uh(rng);
    const double yaw = uyaw(rng);
    s.n_WorldPalm = Eigen::Vector3d(-std::cos(yaw), std::sin(yaw), 0.0);
    s.p_WorldPalm_m = Eigen::Vector3d(s.p_WorldPelvis_m.x() - 0.5, s.p_WorldPelvis_m.y() - 0.15,
                                      (0.53 + 0.37 * uz(rng)) * s.height_m);
    std::vector<hs::RayPrimitive> prims;
    ht::addFloor(prims);
    const ht::PersonTruth truth = ht::addPerson(s, prims);
    hs::DepthCameraParams cp;
    cp.seed = 100 + static_cast<std::uint64_t>(t);
    hs::DepthCamera camera(cp);
    hs::DepthCloud frame;
    camera.render(prims, frame);
    const UserView v = userOf(camera, frame, p);
    HandMeasurement hand;
    std::string why;
    const Eigen::Vector3f top = topPoint(v.voxels, v.user);
    ASSERT_EQ(findHand(v.voxels, v.user, top, v.p_BaseCamera, p, hand, why), TrackResult::kTracked) << why;
    const Eigen::Vector3d palm_true = ht::X_WorldBase().inverse() * truth.p_WorldPalm_m;
    palm_sq += (hand.p_BasePalm_m.cast<double>() - palm_true).squaredNorm();
    EXPECT_LT((hand.p_BasePalm_m.cast<double>() - palm_true).norm(), 0.04) << "trial " << t;
    EXPECT_FALSE(hand.back_seen);  // the camera behind the board sees the palm itself
    ASSERT_TRUE(hand.normal_valid) << "trial " << t;
    normal_deg_max = std::max(normal_deg_max, std::acos(std::min(1.0, hand.n_BasePalm.cast<double>().dot(truth.n_WorldPalm))) * 180 / kPi);
    Eigen::Vector3f head;
    ASSERT_TRUE(findHead(v.voxels, v.user, hand.indices, top, v.p_BaseCamera, p, head));
    const Eigen::Vector3d head_true = ht::X_WorldBase().inverse() * truth.p_WorldHead_m;
    head_sq += (head.cast<double>() - head_true).squaredNorm();
    EXPECT_LT((head.cast<double>() - head_true).norm(), 0.03) << "trial " << t;
  }
  // Measured: palm 13 mm rms (one palm seen at a grazing angle: 37 mm, its normal 27 deg off;
  // the others 4 to 15 mm), head well within 20 mm.
  EXPECT_LT(std::sqrt(palm_sq / trials), 0.015);
  EXPECT_LT(std::sqrt(head_sq / trials), 0.020);
  EXPECT_LT(normal_deg_max, 30.0);
}

TEST(TrackingHandAndHead, SeenFromBehindTheUserThePalmIsAHandsThicknessBeyondTheBack) {
  // A camera behind the user sees the back of the hand: the correction moves the estimate
  // by the hand's thickness onto the palm; without it the estimate is that far off.
  TrackerParams p;
  p.volume_max_x_m = 2.3;  // the camera stands at x 3.5 m (world): not in the volume
  ht::PersonSpec s;
  s.p_WorldPelvis_m = Eigen::Vector2d(1.5, 0.0);
  s.p_WorldPalm_m = Eigen::Vector3d(0.95, -0.12, 1.3);
  std::vector<hs::RayPrimitive> prims;
  ht::addFloor(prims);
  const ht::PersonTruth truth = ht::addPerson(s, prims);
  hs::DepthCamera camera(hs::DepthCameraParams{}, hs::cameraLookAt(Eigen::Vector3d(3.0, -2.0, 2.2), Eigen::Vector3d(1.2, -0.1, 0.8)));
  hs::DepthCloud frame;
  camera.render(prims, frame);
  const UserView v = userOf(camera, frame, p);
  HandMeasurement hand;
  std::string why;
  const Eigen::Vector3f top = topPoint(v.voxels, v.user);
  ASSERT_EQ(findHand(v.voxels, v.user, top, v.p_BaseCamera, p, hand, why), TrackResult::kTracked) << why;
  EXPECT_TRUE(hand.back_seen);
  const Eigen::Vector3d palm_true = ht::X_WorldBase().inverse() * truth.p_WorldPalm_m;
  // Along the palm's normal (the bias the correction is for); in the plane the visible part
  // of the back (the forearm hides some of it from here) sets the error.
  const Eigen::Vector3d n = truth.n_WorldPalm;
  const double corrected = (hand.p_BasePalm_m.cast<double>() - palm_true).dot(n);
  EXPECT_LT(std::abs(corrected), 0.010);
  EXPECT_LT((hand.p_BasePalm_m.cast<double>() - palm_true).norm(), 0.04);
  TrackerParams uncorrected = p;
  uncorrected.hand_thickness_m = 0.0;
  HandMeasurement raw;
  ASSERT_EQ(findHand(v.voxels, v.user, top, v.p_BaseCamera, uncorrected, raw, why), TrackResult::kTracked);
  EXPECT_LT((raw.p_BasePalm_m.cast<double>() - palm_true).dot(n), -0.018);  // the back: 25 mm behind the palm
}

TEST(TrackingHandAndHead, AHandAtTheSideOrHiddenIsNoReachingHand) {
  TrackerParams p;
  for (const bool hidden : {false, true}) {
    ht::PersonSpec s;
    s.reaching = hidden;  // hidden: reaching, but the palm is not seen (only the arm)
    s.palm_visible = false;
    std::vector<hs::RayPrimitive> prims;
    ht::addFloor(prims);
    ht::addPerson(s, prims);
    hs::DepthCamera camera;
    hs::DepthCloud frame;
    camera.render(prims, frame);
    const UserView v = userOf(camera, frame, p);
    HandMeasurement hand;
    std::string why;
    const TrackResult r = findHand(v.voxels, v.user, topPoint(v.voxels, v.user), v.p_BaseCamera, p, hand, why);
    if (!hidden) {
      EXPECT_EQ(r, TrackResult::kHandHidden);
      EXPECT_NE(why.find("no reaching hand"), std::string::npos) << why;
    } else {
      // The forearm still reaches: its end is taken for the hand (the arm is what is seen); the
      // palm estimate then lies short of the true palm - the tracker's tests check the
      // confidence of that case (few face points).
      EXPECT_TRUE(r == TrackResult::kTracked || r == TrackResult::kHandHidden);
    }
  }
}

// The robot's shadow: a point on the line from the camera through a link's shape, beyond it, is
// hidden; a point beside the robot is not; a palm about a hidden point is mostly hidden, one
// beside the robot not at all, one outside the user volume wholly.
TEST(TrackingHiddenPalm, ThePalmBehindALinkIsHiddenBesideItSeenOutsideTheVolumeNot) {
  const RobotShapes robot = RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames());
  std::vector<PosedShape> shapes;
  robot.pose(ht::homeJoints(), 0.0, shapes);
  std::vector<PosedShape> occluders;
  const PosedShape* link4 = nullptr;
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    if (robot.shapes()[s].link == "board_link") continue;
    occluders.push_back(shapes[s]);
    if (robot.shapes()[s].link == "iiwa_link_4") link4 = &shapes[s];
  }
  ASSERT_NE(link4, nullptr);
  const hs::DepthCamera camera{hs::DepthCameraParams{}};
  const Eigen::Vector3f cam = ht::X_BaseCamera(camera).translation().cast<float>();
  const Eigen::Vector3f through = link4->p_BaseCentre_m;
  const Eigen::Vector3f behind = cam + 1.6f * (through - cam);  // on past the link, away from the camera
  EXPECT_TRUE(hiddenFromCamera(occluders, behind, cam));
  EXPECT_FALSE(hiddenFromCamera(occluders, cam + 0.8f * (through - cam), cam));  // in front of it
  const Eigen::Vector3f beside = behind + Eigen::Vector3f(0.0f, 0.8f, 0.0f);
  EXPECT_FALSE(hiddenFromCamera(occluders, beside, cam));
  const UserVolume volume = UserVolume::fromParams(TrackerParams{});
  ASSERT_TRUE(volume.contains(behind) && volume.contains(beside));
  EXPECT_GE(palmHiddenFraction(occluders, behind, cam, 0.035, volume), 0.5);
  EXPECT_EQ(palmHiddenFraction(occluders, beside, cam, 0.035, volume), 0.0);
  // Out of the user volume (beyond its far end): not seen by the tracker.
  EXPECT_EQ(palmHiddenFraction(occluders, Eigen::Vector3f(volume.max_m.x() + 0.5f, 0.0f, 0.3f), cam, 0.035, volume), 1.0);
  // Without occluders only the volume counts.
  EXPECT_EQ(palmHiddenFraction({}, behind, cam, 0.035, volume), 0.0);
}

TEST(TrackingKalman, ConvergesOnAConstantVelocityAndPredicts) {
  ConstantVelocityKalman kf(0.01, 0.006);  // nearly a line fit
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.006);
  const Eigen::Vector3d p0(1.0, 0.0, 0.3), v(-0.8, 0.2, 0.1);
  for (int k = 0; k <= 30; ++k) {
    const double t = k / 30.0;
    kf.update(t, p0 + v * t + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  EXPECT_LT((kf.velocity() - v).norm(), 0.05);
  const Eigen::Vector3d predicted = kf.positionAt(1.0 + 0.05);
  EXPECT_LT((predicted - (p0 + v * 1.05)).norm(), 0.006);
  // An update in the past changes nothing of the time.
  const double t = kf.time();
  kf.update(t - 0.5, kf.position());
  EXPECT_EQ(kf.time(), t);
}

}  // namespace
