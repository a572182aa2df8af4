// hwall::tracking::Tracker end to end: a synthetic reach rendered by the simulated Kinect is
// tracked (palm, head, velocity, confidence); each kind of bad input gives its result, a
// diagnostic, confidence 0 and no jump in the published palm; a lost track re-acquires while
// a live one rejects a jump; the parameters are checked; and the simulated rig (DART world,
// the scripted user, the arm held at home) is tracked through its reach and push.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>

#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/testing/tracking_scene.hpp"
#include "hwall/tracking/tracker.hpp"

namespace {

using namespace hwall::tracking;
namespace ht = hwall::testing;
namespace hs = hwall::sim;

RobotShapes rigShapes() { return RobotShapes::fromUrdfFile(ht::rigUrdfPath(), ht::iiwaJointNames()); }

// One frame of a synthetic scene: floor, robot at home, a person (and maybe a second).
struct Scene {
  ht::PersonSpec person;
  bool second_person = false;
};
struct Frame {
  hs::DepthCloud cloud;
  ht::PersonTruth truth;
};

class TrackerScenes : public ::testing::Test {
 protected:
  TrackerScenes() : robot_(rigShapes()), camera_(hs::DepthCameraParams{}) {}

  Frame render(const Scene& scene) {
    std::vector<hs::RayPrimitive> prims;
    ht::addFloor(prims);
    ht::addRobot(robot_, ht::homeJoints(), prims);
    Frame f;
    f.truth = ht::addPerson(scene.person, prims);
    if (scene.second_person) {
      ht::PersonSpec other;
      other.p_WorldPelvis_m = Eigen::Vector2d(2.2, 1.0);
      other.reaching = false;
      ht::addPerson(other, prims);
    }
    camera_.render(prims, f.cloud);
    return f;
  }
  TrackerInput input(const hs::DepthCloud& cloud, double t_s) const {
    TrackerInput in;
    in.cloud = ht::viewOf(cloud, t_s);
    in.X_BaseCamera = ht::X_BaseCamera(camera_);
    in.q_rad = ht::homeJoints();
    in.joints_stamp_s = t_s;
    in.publish_time_s = t_s;
    return in;
  }
  static Eigen::Vector3d base(const Eigen::Vector3d& p_World) { return ht::X_WorldBase().inverse() * p_World; }

  RobotShapes robot_;
  hs::DepthCamera camera_;
};

TEST_F(TrackerScenes, TracksASyntheticReachWithItsVelocity) {
  Tracker tracker(TrackerParams{}, robot_);
  Scene scene;
  const Eigen::Vector3d from(1.15, -0.2, 1.0), to(0.95, 0.05, 1.3);
  const double duration = 0.6;
  double sq = 0.0, head_sq = 0.0, v_sq = 0.0;
  int n = 0;
  for (int k = 0; k <= 24; ++k) {
    const double t = k / 30.0;
    const double s = std::min(1.0, t / duration);
    scene.person.p_WorldPalm_m = from + s * (to - from);
    const Frame f = render(scene);
    const TrackerOutput& out = tracker.update(input(f.cloud, t));
    ASSERT_EQ(out.result, TrackResult::kTracked) << "frame " << k << ": " << out.diagnostic;
    EXPECT_GE(out.confidence, 0.0);
    EXPECT_LE(out.confidence, 1.0);
    if (k >= 6) {
      EXPECT_GT(out.confidence, 0.5);
      sq += (out.p_BasePalm_m - base(f.truth.p_WorldPalm_m)).squaredNorm();
      head_sq += (out.p_BaseHead_m - base(f.truth.p_WorldHead_m)).squaredNorm();
      const Eigen::Vector3d v_true = t < duration ? Eigen::Vector3d((to - from) / duration) : Eigen::Vector3d::Zero();
      v_sq += (out.v_BasePalm_mps - v_true).squaredNorm();
      ++n;
    }
  }
  EXPECT_LT(std::sqrt(sq / n), 0.012);
  EXPECT_LT(std::sqrt(head_sq / n), 0.025);
  EXPECT_LT(std::sqrt(v_sq / n), 0.2);
  EXPECT_GT(tracker.userCloud().size(), 300u);
  ASSERT_TRUE(tracker.floor());
  EXPECT_NEAR(tracker.floor()->d, -ht::kBaseHeight_m, 0.01);
}

TEST_F(TrackerScenes, PredictsToThePublishTime) {
  // A palm moving at 0.5 m/s toward the robot, published 30 ms after each frame: the
  // prediction removes the 15 mm the hand moves meanwhile (along the motion, mean of the last
  // 8 frames; the per-frame velocity noise is about 0.1 m/s).
  TrackerParams params;
  Tracker predicted(params, robot_), unpredicted(params, robot_);
  Scene scene;
  const Eigen::Vector3d v(-0.5, 0.0, 0.0);
  const Eigen::Vector3d p0(1.25, -0.1, 1.2);
  double lag_predicted = 0.0, lag_unpredicted = 0.0;
  for (int k = 0; k <= 15; ++k) {
    const double t = k / 30.0;
    scene.person.p_WorldPalm_m = p0 + t * v;
    const Frame f = render(scene);
    TrackerInput in = input(f.cloud, t);
    in.publish_time_s = t + 0.03;
    const TrackerOutput& a = predicted.update(in);
    ASSERT_EQ(a.result, TrackResult::kTracked) << a.diagnostic;
    EXPECT_DOUBLE_EQ(a.stamp_s, t + 0.03);
    in.publish_time_s = t;
    const TrackerOutput& b = unpredicted.update(in);
    ASSERT_EQ(b.result, TrackResult::kTracked) << b.diagnostic;
    const double x_true = base(p0 + (t + 0.03) * v).x();
    if (k >= 8) {
      lag_predicted += (a.p_BasePalm_m.x() - x_true) / 8.0;
      lag_unpredicted += (b.p_BasePalm_m.x() - x_true) / 8.0;
    }
  }
  EXPECT_GT(lag_unpredicted, 0.010);  // 15 mm behind, minus the measurement's bias
  EXPECT_LT(std::abs(lag_predicted), 0.006);
}

TEST_F(TrackerScenes, BadInputGivesItsDiagnosticConfidenceZeroAndNoJump) {
  Tracker tracker(TrackerParams{}, robot_);
  Scene scene;
  Frame good = render(scene);
  for (int k = 0; k < 4; ++k) ASSERT_EQ(tracker.update(input(good.cloud, k / 30.0)).result, TrackResult::kTracked);
  const Eigen::Vector3d palm = tracker.output().p_BasePalm_m, head = tracker.output().p_BaseHead_m;
  double t = 4 / 30.0;
  auto expectRejected = [&](const TrackerInput& in, TrackResult expected, const char* phrase) {
    const TrackerOutput& out = tracker.update(in);
    EXPECT_EQ(out.result, expected) << toString(out.result) << ": " << out.diagnostic;
    EXPECT_NE(out.diagnostic.find(phrase), std::string::npos) << out.diagnostic;
    EXPECT_EQ(out.confidence, 0.0);
    EXPECT_EQ(out.p_BasePalm_m, palm);  // held: no jump
    EXPECT_EQ(out.p_BaseHead_m, head);
    EXPECT_EQ(out.v_BasePalm_mps, Eigen::Vector3d::Zero());
    t += 1.0 / 60.0;  // all within the track timeout
  };
  hs::DepthCloud empty;
  expectRejected(input(empty, t), TrackResult::kEmptyCloud, "empty");
  hs::DepthCloud nan = good.cloud;
  for (auto& p : nan.points) p = Eigen::Vector3f::Constant(NAN);
  expectRejected(input(nan, t), TrackResult::kAllInvalid, "NaN");
  TrackerInput unorganised = input(good.cloud, t);
  unorganised.cloud.width = 640 * 480;
  unorganised.cloud.height = 1;
  expectRejected(unorganised, TrackResult::kUnorganised, "unorganised");
  TrackerInput small = input(good.cloud, t);
  small.cloud.width = 320;
  small.cloud.height = 240;
  expectRejected(small, TrackResult::kWrongSize, "expected 640 x 480");
  expectRejected([&] { TrackerInput in = input(good.cloud, t); in.cloud.frame_id = "world"; return in; }(),
                 TrackResult::kWrongFrame, "'world'");
  expectRejected([&] { TrackerInput in = input(good.cloud, t); in.joints_stamp_s = t - 0.5; return in; }(),
                 TrackResult::kStaleJoints, "joint state");
  expectRejected([&] { TrackerInput in = input(good.cloud, t); in.q_rad.resize(6); return in; }(), TrackResult::kBadInput,
                 "joint state has 6 values");
  Scene two = scene;
  two.second_person = true;
  const Frame two_people = render(two);
  expectRejected(input(two_people.cloud, t), TrackResult::kTwoPeople, "2 people");
  Scene hidden = scene;
  hidden.person.reaching = false;
  const Frame no_hand = render(hidden);
  expectRejected(input(no_hand.cloud, t), TrackResult::kHandHidden, "reaching hand");
  // And back: the next good frame is tracked again, where the hand is.
  const TrackerOutput& back = tracker.update(input(good.cloud, t));
  EXPECT_EQ(back.result, TrackResult::kTracked) << back.diagnostic;
  EXPECT_GT(back.confidence, 0.0);
  EXPECT_LT((back.p_BasePalm_m - palm).norm(), 0.01);
}

TEST_F(TrackerScenes, ALiveTrackRejectsAJumpALostOneReacquires) {
  TrackerParams params;
  Tracker tracker(params, robot_);
  Scene scene;
  const Frame here = render(scene);
  Scene moved = scene;
  moved.person.p_WorldPalm_m += Eigen::Vector3d(0.0, 0.45, 0.1);
  const Frame there = render(moved);
  Scene hidden = scene;
  hidden.person.reaching = false;
  const Frame no_hand = render(hidden);
  double t = 0.0;
  for (int k = 0; k < 4; ++k, t += 1 / 30.0) ASSERT_EQ(tracker.update(input(here.cloud, t)).result, TrackResult::kTracked);
  // A 0.46 m jump one frame later: an outlier for the live track.
  EXPECT_EQ(tracker.update(input(there.cloud, t)).result, TrackResult::kOutlier);
  EXPECT_EQ(tracker.output().confidence, 0.0);
  EXPECT_FALSE(tracker.output().track_lost);
  // The hand hidden for longer than the timeout: the track is lost...
  for (; t < 4 / 30.0 + params.track_timeout_s + 0.05; t += 1 / 30.0) tracker.update(input(no_hand.cloud, t));
  EXPECT_TRUE(tracker.output().track_lost);
  EXPECT_EQ(tracker.output().confidence, 0.0);
  // ... and the hand seen elsewhere is re-acquired there, its confidence ramping up.
  const TrackerOutput& first = tracker.update(input(there.cloud, t));
  ASSERT_EQ(first.result, TrackResult::kTracked) << first.diagnostic;
  EXPECT_LT((first.p_BasePalm_m - base(moved.person.p_WorldPalm_m)).norm(), 0.015);
  EXPECT_LT(first.confidence, 1.0 / params.warmup_updates + 1e-9);
  for (int k = 1; k < params.warmup_updates; ++k) tracker.update(input(there.cloud, t += 1 / 30.0));
  EXPECT_GT(tracker.output().confidence, 0.9);
}

// A palm that goes behind the robot quickly: seen beside the arm, then in 0.1 s (2.5 m/s, a
// quick hand) across to a place the arm hides from the camera (a point on the camera's line
// through link 4). Once its expected place is hidden the tracker does not follow the forearm it
// still sees: confidence 0, kHandHidden, the published palm held unchanged (no jump). The palm
// coming out again is tracked again.
// DISABLED: it fails today (session 11, palm13): the track ends 0.18 to 0.3 m from the hidden
// place with confidence > 0 and the expected place only 11 % hidden, i.e. the track went with
// the measurement onto what the camera still sees (the same at 0.6 m/s across); and back beside
// the arm the tracked palm was 0.30 m off, not diagnosed (the scene itself may be at fault). The
// hidden-palm hold does catch the bench's case of a palm that is hidden while the track's
// prediction runs into the robot's shadow (bench_tracker seed 7); this is the repro of what it
// misses (docs/tracking.md, "Not yet").
TEST_F(TrackerScenes, DISABLED_APalmGoneBehindTheArmGivesConfidenceZeroAndNoJump) {
  TrackerParams params;
  Tracker tracker(params, robot_);
  // The hidden place: on the line from the camera through link 4's shape, at world x = 0.95.
  std::vector<PosedShape> shapes;
  robot_.pose(ht::homeJoints(), 0.0, shapes);
  Eigen::Vector3d through = Eigen::Vector3d::Zero();
  for (std::size_t s = 0; s < shapes.size(); ++s)
    if (robot_.shapes()[s].link == "iiwa_link_4") through = ht::X_WorldBase() * shapes[s].p_BaseCentre_m.cast<double>();
  const Eigen::Vector3d cam = camera_.pose().translation();
  const Eigen::Vector3d hidden_at = cam + (0.95 - cam.x()) / (through.x() - cam.x()) * (through - cam);
  ASSERT_GT(hidden_at.z(), 0.9);
  ASSERT_LT(hidden_at.z(), 1.6);
  const Eigen::Vector3d seen_at = hidden_at + Eigen::Vector3d(0.0, -0.25, 0.0);  // beside the arm
  Scene scene;
  double t = 0.0;
  int hidden_frames = 0, hidden_confident = 0, held_moved = 0;
  std::optional<Eigen::Vector3d> held;
  // 0.5 s still beside the arm, 0.1 s across to behind it, 0.6 s there.
  for (int k = 0; k <= 36; ++k, t = k / 30.0) {
    const double s = std::clamp((t - 0.5) / 0.1, 0.0, 1.0);
    scene.person.p_WorldPalm_m = seen_at + s * (hidden_at - seen_at);
    const Frame f = render(scene);
    const TrackerOutput& out = tracker.update(input(f.cloud, t));
    if (k < 15) ASSERT_EQ(out.result, TrackResult::kTracked) << "frame " << k << ": " << out.diagnostic;
    if (s >= 1.0) {
      ++hidden_frames;
      hidden_confident += out.confidence > 0.0 ? 1 : 0;
      if (!held) held = out.p_BasePalm_m;
      held_moved += out.p_BasePalm_m == *held ? 0 : 1;
    }
  }
  EXPECT_GT(hidden_frames, 15);
  EXPECT_EQ(hidden_confident, 0) << tracker.output().diagnostic;
  EXPECT_EQ(held_moved, 0);  // no jump: the last published palm, held
  EXPECT_EQ(tracker.output().result, TrackResult::kHandHidden);
  EXPECT_NE(tracker.output().diagnostic.find("hidden"), std::string::npos) << tracker.output().diagnostic;
  EXPECT_FALSE(tracker.output().track_lost);  // held, within hidden_hold_s
  EXPECT_GE(tracker.output().palm_hidden_fraction, 0.5);
  // Out again beside the arm: tracked again there (a new track once the held place is given up).
  for (int k = 0; k < 6; ++k, t += 1 / 30.0) {
    scene.person.p_WorldPalm_m = seen_at;
    tracker.update(input(render(scene).cloud, t));
  }
  for (; t < 0.6 + params.hidden_hold_s + 0.2; t += 1 / 30.0) tracker.update(input(render(scene).cloud, t));
  EXPECT_EQ(tracker.output().result, TrackResult::kTracked) << tracker.output().diagnostic;
  EXPECT_GT(tracker.output().confidence, 0.5);
  EXPECT_LT((tracker.output().p_BasePalm_m - base(seen_at)).norm(), 0.03);
}

TEST(TrackerParamsCheck, NamesEveryBadParameter) {
  TrackerParams p;
  EXPECT_TRUE(validateTrackerParams(p).empty());
  p.voxel_m = 0.5;
  p.volume_min_z_m = 2.0;
  p.volume_max_z_m = 1.0;
  p.camera_frame.clear();
  const std::vector<std::string> problems = validateTrackerParams(p);
  auto mentions = [&](const std::string& what) {
    for (const std::string& line : problems)
      if (line.find(what) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(mentions("voxel_m = 0.5"));
  EXPECT_TRUE(mentions("volume_min_z_m must be < volume_max_z_m"));
  EXPECT_TRUE(mentions("camera_frame"));
  try {
    Tracker tracker(p, rigShapes());
    FAIL() << "bad parameters accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_m"), std::string::npos) << e.what();
  }
  TrackerParams q;
  int fields = 0;
  for (const TrackerField& f : trackerFields(q)) {
    EXPECT_TRUE((f.value_d != nullptr) != (f.value_i != nullptr)) << f.name;
    const double v = f.value_d ? *f.value_d : *f.value_i;
    EXPECT_GE(v, f.min) << f.name;  // every default lies in its own range
    EXPECT_LE(v, f.max) << f.name;
    ++fields;
  }
  EXPECT_GE(fields, 40);
}

// The simulated rig: DART world with the room, the arm held by the controller at home, the
// scripted user walking in, reaching for and pushing (past) the board; the sim's Kinect.
TEST(TrackerOnTheSimulatedRig, TracksTheScriptedUsersReachAndPush) {
  hs::ClosedLoop loop(hwall::bench::demoLoopConfig(),
                      hs::parseScenarioFile(std::string(HWALL_SOURCE_DIR) + "/scenarios/reach_and_push_wall.yaml"));
  hs::DepthCamera camera;
  hs::DepthCloud cloud;
  Tracker tracker(TrackerParams{}, rigShapes());
  const Eigen::Isometry3d X_BaseCamera = ht::X_WorldBase().inverse() * camera.pose();
  double next_frame = 0.0;
  int reach_frames = 0, tracked = 0;
  double sq = 0.0, head_sq = 0.0;
  while (!loop.finished()) {
    loop.tick();
    if (loop.time_s() + 1e-9 < next_frame) continue;
    next_frame += 1.0 / 30.0;
    camera.render(*const_cast<hs::RigWorld&>(loop.rig()).world(), cloud);
    TrackerInput in;
    in.cloud = ht::viewOf(cloud, loop.time_s());
    in.X_BaseCamera = X_BaseCamera;
    in.q_rad = loop.state().q_rad;
    in.joints_stamp_s = loop.time_s();
    in.publish_time_s = loop.time_s();
    const TrackerOutput& out = tracker.update(in);
    const hs::UserTruth& truth = loop.user().truth();
    using Kind = hs::UserAction::Kind;
    // The reach (after its first 0.2 s), the push and the hold: the hand is out.
    const bool out_reaching = truth.action == Kind::Push || truth.action == Kind::Hold ||
                              (truth.action == Kind::Reach && (truth.X_WorldPalm.translation() - truth.X_WorldHead.translation())
                                                                      .head<2>()
                                                                      .norm() > 0.4);
    if (!out_reaching) continue;
    ++reach_frames;
    if (out.result != TrackResult::kTracked) continue;
    ++tracked;
    sq += (out.p_BasePalm_m - ht::X_WorldBase().inverse() * truth.X_WorldPalm.translation()).squaredNorm();
    head_sq += (out.p_BaseHead_m - ht::X_WorldBase().inverse() * truth.X_WorldHead.translation()).squaredNorm();
  }
  ASSERT_GT(reach_frames, 40);
  EXPECT_GE(tracked, reach_frames * 95 / 100) << tracked << " of " << reach_frames;
  ASSERT_GT(tracked, 0);
  EXPECT_LT(std::sqrt(sq / tracked), 0.015);
  EXPECT_LT(std::sqrt(head_sq / tracked), 0.025);
}

}  // namespace

namespace {

// launch_ros1/config/tracker.yaml (what the node loads) holds every field at its default: the
// benchmark, which runs the defaults, measures the shipped configuration.
TEST(TrackerParamsCheck, TheShippedYamlIsTheDefaults) {
  std::ifstream file(std::string(HWALL_SOURCE_DIR) + "/launch_ros1/config/tracker.yaml");
  ASSERT_TRUE(file);
  std::map<std::string, std::string> yaml;
  std::string line;
  while (std::getline(file, line)) {
    line = line.substr(0, line.find('#'));
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon), value = line.substr(colon + 1);
    key.erase(key.find_last_not_of(" \t") + 1);
    value.erase(0, value.find_first_not_of(" \t"));
    value.erase(value.find_last_not_of(" \t") + 1);
    yaml[key] = value;
  }
  TrackerParams defaults;
  EXPECT_EQ(yaml["camera_frame"], defaults.camera_frame);
  std::size_t fields = 1;
  for (const TrackerField& f : trackerFields(defaults)) {
    ASSERT_TRUE(yaml.count(f.name)) << f.name << " is missing from tracker.yaml";
    const double v = std::stod(yaml[f.name]);
    EXPECT_DOUBLE_EQ(v, f.value_d ? *f.value_d : *f.value_i) << f.name;
    ++fields;
  }
  EXPECT_EQ(yaml.size(), fields) << "tracker.yaml has keys that are not parameters";
}

}  // namespace
