// cpp/nodes/control_loop.hpp, the controller node's 1 kHz path without ROS: what the other
// threads hand over arrives in order at the next tick (newest target wins, drops counted; a
// reset answered there), statuses go out at their rate and on every change of mode, the
// path allocates nothing, and a flood of targets from another thread never blocks it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include "control_loop.hpp"
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::control::ControllerStatus;
using hwall::control::Fault;
using hwall::control::Mode;
using hwall::control::RobotState;
using hwall::control::UserHand;
using hwall::nodes::ControlLoop;
using hwall::nodes::ResetOutcome;
using hwall::nodes::ResetReply;
using hwall::nodes::StatusSnapshot;

struct FakeTarget {
  std::uint32_t id = 0;
  double payload[16] = {};  // a target is more than a word: copies must not tear
};

// Records what the loop calls, in order, like HapticController would see it. Allocation-free.
class FakeController {
 public:
  FakeController() : tau_(Eigen::VectorXd::Zero(7)) {}
  void start(const RobotState& s) {
    if (s.q_rad.size() != 7) throw std::invalid_argument("bad state");
    status_.mode = Mode::kIdle;
  }
  void applyTarget(const FakeTarget& t, double t_s) noexcept {
    applied_ids_ok_ = applied_ids_ok_ && t.id > status_.target_id;
    for (double p : t.payload) applied_ids_ok_ = applied_ids_ok_ && p == static_cast<double>(t.id);
    status_.target_id = t.id;
    status_.mode = Mode::kApproach;
    applied_count_ += 1;
    applied_at_s_ = t_s;
  }
  void setUserHand(const UserHand& hand) noexcept { hand_ = hand; }
  const Eigen::VectorXd& update(const RobotState& s) noexcept {
    updates_ += 1;
    if (!std::isfinite(s.q_rad[0])) {
      status_.mode = Mode::kSafeStop;
      status_.fault = Fault::kStateNotFinite;
      last_good_ = false;
    } else {
      last_good_ = true;
    }
    tau_[0] = s.t_s;
    return tau_;
  }
  bool resetFault() {
    if (status_.mode != Mode::kSafeStop || !last_good_) return false;
    status_.mode = Mode::kIdle;
    status_.fault = Fault::kNone;
    return true;
  }
  void noteUpdateWork(double work_s) noexcept { work_s_ = work_s; }
  const ControllerStatus& status() const { return status_; }

  ControllerStatus status_;
  Eigen::VectorXd tau_;
  UserHand hand_;
  bool applied_ids_ok_ = true;
  bool last_good_ = true;
  long applied_count_ = 0;
  long updates_ = 0;
  double applied_at_s_ = -1.0;
  double work_s_ = 0.0;
};

using Loop = ControlLoop<FakeController, FakeTarget>;

RobotState stateAt(double t_s) {
  RobotState s;
  s.t_s = t_s;
  s.q_rad = Eigen::VectorXd::Zero(7);
  s.qdot_rad_s = Eigen::VectorXd::Zero(7);
  s.tau_measured_Nm = Eigen::VectorXd::Zero(7);
  return s;
}

FakeTarget target(std::uint32_t id) {
  FakeTarget t;
  t.id = id;
  for (double& p : t.payload) p = id;
  return t;
}

std::vector<StatusSnapshot> drain(Loop& loop) {
  std::vector<StatusSnapshot> out;
  StatusSnapshot s;
  while (loop.popStatus(s)) out.push_back(s);
  return out;
}

TEST(ControlLoop, StartPublishesAFirstStatusAndRefusesABadState) {
  FakeController c;
  Loop loop(c, 0.01);
  RobotState bad = stateAt(0.0);
  bad.q_rad.resize(3);
  EXPECT_THROW(loop.start(bad, 0), std::invalid_argument);
  EXPECT_FALSE(loop.started());
  loop.start(stateAt(1.0), 5);
  EXPECT_TRUE(loop.started());
  EXPECT_EQ(loop.lastStateTime_s(), 1.0);
  EXPECT_EQ(loop.lastStateWall_ns(), 5);
  const auto statuses = drain(loop);
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_TRUE(statuses[0].first);
}

TEST(ControlLoop, TheNewestTargetIsAppliedAtTheNextTickAndDropsAreCounted) {
  FakeController c;
  Loop loop(c, 0.01);
  loop.start(stateAt(0.0), 0);
  loop.postTarget(target(1));
  loop.postTarget(target(2));
  loop.postTarget(target(3));
  EXPECT_EQ(c.applied_count_, 0);  // nothing until the control thread ticks
  loop.step(stateAt(0.001), 1);
  EXPECT_EQ(c.applied_count_, 1);
  EXPECT_EQ(c.status_.target_id, 3u);
  EXPECT_EQ(c.applied_at_s_, 0.001);  // at the tick's state time
  EXPECT_EQ(loop.targetsDropped(), 2u);
  loop.step(stateAt(0.002), 2);
  EXPECT_EQ(c.applied_count_, 1);  // applied once
}

TEST(ControlLoop, TheUserHandReachesTheController) {
  FakeController c;
  Loop loop(c, 0.01);
  loop.start(stateAt(0.0), 0);
  UserHand hand;
  hand.tracked = true;
  hand.t_s = 0.0005;
  hand.p_BaseHand_m = Eigen::Vector3d(0.5, 0.1, 0.3);
  loop.postUserHand(hand);
  loop.step(stateAt(0.001), 1);
  EXPECT_TRUE(c.hand_.tracked);
  EXPECT_EQ(c.hand_.p_BaseHand_m, hand.p_BaseHand_m);
}

TEST(ControlLoop, StatusAtItsRateInStateTimeAndOnEveryChangeOfMode) {
  FakeController c;
  Loop loop(c, 0.01);
  loop.start(stateAt(0.0), 0);
  drain(loop);
  for (int k = 1; k <= 100; ++k) loop.step(stateAt(k * 0.001), k);  // 0.1 s of ticks
  EXPECT_EQ(drain(loop).size(), 10u);  // at 0.01, 0.02, ..., 0.1 s (t = 0 was start's)
  loop.postTarget(target(1));          // IDLE -> APPROACH at the next tick
  loop.step(stateAt(0.1005), 101);
  const auto statuses = drain(loop);
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_EQ(statuses[0].status.mode, Mode::kApproach);
  EXPECT_EQ(statuses[0].t_s, 0.1005);
}

TEST(ControlLoop, ResetIsAnsweredByTheControlThreadAtItsNextTick) {
  FakeController c;
  Loop loop(c, 0.01);
  loop.start(stateAt(0.0), 0);
  ResetReply reply;
  std::uint64_t request = loop.requestReset();
  EXPECT_FALSE(loop.resetReply(request, reply));  // not answered before a tick
  loop.step(stateAt(0.001), 1);
  ASSERT_TRUE(loop.resetReply(request, reply));
  EXPECT_EQ(reply.outcome, ResetOutcome::kNotInSafeStop);

  RobotState nan_state = stateAt(0.002);
  nan_state.q_rad[0] = std::nan("");
  loop.step(nan_state, 2);  // SAFE_STOP, last state bad
  request = loop.requestReset();
  loop.step(stateAt(0.003), 3);  // answered before this tick's update: still bad
  ASSERT_TRUE(loop.resetReply(request, reply));
  EXPECT_EQ(reply.outcome, ResetOutcome::kStillUnsafe);
  EXPECT_EQ(reply.mode, Mode::kSafeStop);
  request = loop.requestReset();
  loop.step(stateAt(0.004), 4);  // the last state (0.003) was good
  ASSERT_TRUE(loop.resetReply(request, reply));
  EXPECT_EQ(reply.outcome, ResetOutcome::kReset);
  EXPECT_EQ(c.status_.mode, Mode::kIdle);
}

TEST(ControlLoop, StepAllocatesNothing) {
  FakeController c;
  Loop loop(c, 0.002);
  loop.start(stateAt(0.0), 0);
  const RobotState s = stateAt(0.0);
  RobotState tick = s;  // preallocated like the node's state
  UserHand hand;
  hand.tracked = true;
  g_allocations = 0;
  g_count_allocations = true;
  for (int k = 1; k <= 1000; ++k) {
    tick.t_s = k * 0.001;
    if (k % 7 == 0) loop.postTarget(target(static_cast<std::uint32_t>(k)));
    if (k % 11 == 0) loop.postUserHand(hand);
    if (k % 97 == 0) loop.requestReset();
    loop.step(tick, k);
    loop.noteWork(1e-5);
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_EQ(c.updates_, 1000);
  EXPECT_GT(drain(loop).size(), 0u);
}

TEST(ControlLoop, ATargetFloodFromAnotherThreadNeverBlocksTheTicks) {
  // The producer posts as fast as it can while the control thread ticks; every target is
  // either applied (newest first, never torn, ids only increasing) or counted as dropped,
  // and every tick runs its update (the loop has no lock to wait on).
  FakeController c;
  Loop loop(c, 0.01);
  loop.start(stateAt(0.0), 0);
  constexpr std::uint32_t kTargets = 100000;
  std::atomic<bool> done{false};
  std::thread flood([&] {
    for (std::uint32_t id = 1; id <= kTargets; ++id) loop.postTarget(target(id));
    done.store(true);
  });
  long ticks = 0;
  while (!done.load() || c.status_.target_id != kTargets) {
    ++ticks;
    loop.step(stateAt(static_cast<double>(ticks) * 1e-3), ticks);
    StatusSnapshot s;
    while (loop.popStatus(s)) {
    }
  }
  flood.join();
  EXPECT_TRUE(c.applied_ids_ok_);
  EXPECT_EQ(c.updates_, ticks);
  EXPECT_EQ(static_cast<std::uint64_t>(c.applied_count_) + loop.targetsDropped(), kTargets);
}

}  // namespace

// The loop with the node's real controller adds no
// behaviour of its own: the same states and targets give the same torques, modes and
// targets as calling the controller directly, the target applied at the next tick's time.
#include "hwall/map/map_file.hpp"

namespace {

TEST(ControlLoopWithTheController, GivesTheControllersOwnTorques) {
  using hwall::control::HapticTarget;
  using hwall::control::TargetKind;
  const std::string source = HWALL_SOURCE_DIR;
  const hwall::model::RobotModel model = hwall::model::RobotModel::fromUrdfFile(source + "/description/hwall_rig.urdf");
  const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(
      hwall::map::readMapFile(source + "/maps/iiwa7_board_roll_fixed.hwmap"));
  const hwall::control::ControllerConfig config;
  hwall::control::HapticController direct(model, map, config), looped(model, map, config);
  ControlLoop<hwall::control::HapticController, hwall::control::PreparedTarget> loop(looped, 0.01);

  RobotState s = stateAt(0.0);
  s.q_rad << 0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0;
  direct.start(s);
  loop.start(s, 0);
  HapticTarget wall;
  wall.kind = TargetKind::kStaticWall;
  wall.target_id = 4;
  wall.p_BaseContact_m = Eigen::Vector3d(0.55, 0.0, 0.45);
  for (int k = 1; k <= 300; ++k) {
    s.t_s = k * 0.001;
    s.q_rad[0] = 0.001 * std::sin(0.01 * k);  // a state that changes
    if (k == 50) {
      loop.postTarget(looped.prepareTarget(wall));
      direct.setTarget(wall, s.t_s);  // what the loop does at its next tick
    }
    const Eigen::VectorXd tau_direct = direct.update(s);
    const Eigen::VectorXd& tau_loop = loop.step(s, k);
    ASSERT_EQ(tau_loop, tau_direct) << "tick " << k;
    ASSERT_EQ(looped.status().mode, direct.status().mode) << "tick " << k;
    ASSERT_EQ(looped.status().target_id, direct.status().target_id) << "tick " << k;
  }
  EXPECT_EQ(direct.status().target_id, 4u);
  EXPECT_NE(direct.status().mode, Mode::kIdle);  // the target did something
}

}  // namespace
