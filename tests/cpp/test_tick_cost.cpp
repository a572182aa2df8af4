// ClosedLoop's measurement of the controller's control-thread calls (TickCost): which calls a
// tick's cost holds, the deadline monitor fed with the tick's own work (wall time, or CPU time
// when the scheduler's preemption was the only interruption), the worst ticks kept in order.
// Correctness only: no timing threshold (the figures are the benchmarks').
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/sim/closed_loop.hpp"
#include "hwall/testing/demo_rig.hpp"
#include "hwall/sim/controller_config_yaml.hpp"
#include "hwall/sim/rig_world_yaml.hpp"

namespace {

using hwall::sim::ClosedLoop;
using hwall::sim::ClosedLoopConfig;
using hwall::sim::TickCost;


ClosedLoopConfig demoConfig() { return hwall::bench::demoLoopConfig(); }

hwall::control::HapticTarget wall(std::uint32_t id) {
  hwall::control::HapticTarget t;
  t.kind = hwall::control::TargetKind::kStaticWall;
  t.target_id = id;
  t.wall_yaw_rad = 0.0;
  t.sample_index = -1;
  t.p_BaseContact_m = Eigen::Vector3d(0.80, 0.0, 0.40);
  return t;
}

std::vector<TickCost> run(ClosedLoop& loop, int ticks, int switch_at) {
  std::vector<TickCost> costs;
  loop.streamTarget(wall(1));
  for (int k = 0; k < ticks; ++k) {
    if (k == switch_at) loop.streamTarget(wall(2));
    loop.tick();
    costs.push_back(loop.lastTickCost());
  }
  return costs;
}

TEST(TickCost, HoldsTheTargetsAppliedAndTheUpdateOfEachTick) {
  ClosedLoopConfig config = demoConfig();
  ClosedLoop loop(config);
  const int kTicks = 60, kSwitch = 35;
  const std::vector<TickCost> costs = run(loop, kTicks, kSwitch);
  int applied = 0, changed = 0;
  for (std::size_t k = 0; k < costs.size(); ++k) {
    const TickCost& c = costs[k];
    EXPECT_EQ(c.tick, static_cast<long>(k));
    EXPECT_GT(c.cpu_us, 0.0);
    EXPECT_GE(c.cpu_us, c.apply_cpu_us);
    EXPECT_EQ(c.apply_cpu_us > 0.0, c.targets_applied > 0) << k;
    // Own work: the wall time of a tick that blocked, else its CPU time.
    const bool blocked = c.voluntary_switches > 0 || c.major_faults > 0;
    EXPECT_EQ(c.own_work_us, blocked ? c.wall_us : c.cpu_us) << k;
    EXPECT_EQ(c.mode_after, k + 1 < costs.size() ? costs[k + 1].mode_before : loop.status().mode);
    applied += c.targets_applied;
    changed += c.target_changed;
  }
  // The VR side's 100 Hz at a 1 ms tick: ticks 0, 10, 20, ...; the stream restarted at kSwitch.
  EXPECT_EQ(applied, 4 + 3);
  EXPECT_EQ(changed, 2);  // the first target (after "none") and the switch to id 2
  EXPECT_TRUE(costs[0].target_changed);
  EXPECT_TRUE(costs[kSwitch].target_changed);
  EXPECT_EQ(costs[kSwitch].targets_applied, 1);
  EXPECT_EQ(costs[0].mode_after, hwall::control::Mode::kApproach);
}

TEST(TickCost, WorstTicksAreTheLargestInOrder) {
  ClosedLoopConfig config = demoConfig();
  ClosedLoop loop(config);
  const std::vector<TickCost> costs = run(loop, 80, 40);
  const std::vector<TickCost> worst = loop.worstTickCosts();
  ASSERT_EQ(worst.size(), ClosedLoop::kWorstTicks);
  std::vector<double> all;
  for (const TickCost& c : costs) all.push_back(c.cpu_us);
  std::sort(all.rbegin(), all.rend());
  for (std::size_t i = 0; i < worst.size(); ++i) {
    EXPECT_EQ(worst[i].cpu_us, all[i]) << i;
    EXPECT_EQ(worst[i].cpu_us, costs[static_cast<std::size_t>(worst[i].tick)].cpu_us) << i;
  }
  EXPECT_EQ(loop.worstTickCost().cpu_us, all[0]);
  double unswitched = 0.0;
  for (const TickCost& c : costs)
    if (c.voluntary_switches == 0 && c.involuntary_switches == 0) unswitched = std::max(unswitched, c.cpu_us);
  EXPECT_EQ(loop.maxUnswitchedCpu_us(), unswitched);
}

TEST(TickCost, TheDeadlineMonitorCountsTheOwnWorkAboveItsBudget) {
  for (const double budget_s : {1e-9, 0.01}) {
    ClosedLoopConfig config = demoConfig();
    config.controller.update_work_budget_s = budget_s;
    ClosedLoop loop(config);
    const std::vector<TickCost> costs = run(loop, 40, 20);
    long over = 0;
    double longest_us = 0.0;
    for (const TickCost& c : costs) {
      over += c.own_work_us > 1e6 * budget_s;
      longest_us = std::max(longest_us, c.own_work_us);
    }
    const hwall::control::TickTiming& timing = loop.status().timing;
    EXPECT_EQ(static_cast<long>(timing.deadline_misses), over) << budget_s;
    EXPECT_NEAR(1e6 * timing.update_work_max_s, longest_us, 1e-6) << budget_s;
  }
}

TEST(TickCost, SchedFifoCallsAreGrantedOrRefusedAndTheThreadReturnsToSchedOther) {
  ClosedLoopConfig config = demoConfig();
  config.realtime_calls_priority = 10;
  ClosedLoop loop(config);
  run(loop, 20, 10);
  int policy = -1;
  sched_param param{};
  pthread_getschedparam(pthread_self(), &policy, &param);
  EXPECT_EQ(policy, SCHED_OTHER);  // only the controller's calls run SCHED_FIFO
  // Asked for nothing: nothing granted.
  ClosedLoop plain(demoConfig());
  EXPECT_FALSE(plain.realtimeCallsGranted());
}

}  // namespace
