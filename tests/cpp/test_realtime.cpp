// The controller node's real-time set-up (cpp/nodes/realtime.hpp): what it asks for, and the
// fallback with a warning when the process is not permitted, with injected refusals and with
// the real system calls on a thread that has dropped its capabilities.
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <string>
#include <thread>

#include "realtime.hpp"

namespace {

using hwall::nodes::RealtimeCalls;
using hwall::nodes::RealtimeOutcome;
using hwall::nodes::RealtimePermissions;
using hwall::nodes::RealtimeRequest;

int g_fifo_calls = 0, g_lock_calls = 0, g_fifo_priority = 0;

RealtimeCalls refusingCalls() {
  RealtimeCalls calls;
  calls.set_fifo = [](int priority) -> int {
    ++g_fifo_calls;
    g_fifo_priority = priority;
    return EPERM;
  };
  calls.lock_all = []() -> int {
    ++g_lock_calls;
    return ENOMEM;
  };
  return calls;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The calling thread's scheduling policy and priority.
std::pair<int, int> threadPolicy() {
  int policy = -1;
  sched_param param{};
  pthread_getschedparam(pthread_self(), &policy, &param);
  return {policy, param.sched_priority};
}

TEST(Realtime, RefusedFifoFallsBackToSchedOtherWithAWarning) {
  g_fifo_calls = 0;
  RealtimePermissions p;  // no capability, RLIMIT_RTPRIO 0
  RealtimeOutcome out;
  hwall::nodes::makeThisThreadRealtime(RealtimeRequest{80, false}, p, refusingCalls(), out);
  EXPECT_EQ(g_fifo_calls, 1);
  EXPECT_EQ(g_fifo_priority, 80);
  EXPECT_FALSE(out.fifo);
  EXPECT_EQ(out.priority, 0);
  EXPECT_TRUE(contains(out.warnings, "SCHED_FIFO priority 80 refused")) << out.warnings;
  EXPECT_TRUE(contains(out.warnings, "RLIMIT_RTPRIO 0")) << out.warnings;
  EXPECT_TRUE(contains(out.warnings, "no CAP_SYS_NICE")) << out.warnings;
  EXPECT_TRUE(contains(out.warnings, "ulimit -r 80")) << out.warnings;
  EXPECT_TRUE(contains(out.summary, "SCHED_OTHER")) << out.summary;
  EXPECT_TRUE(contains(out.summary, "256 kB of stack pre-faulted")) << out.summary;
}

TEST(Realtime, PriorityZeroAsksForNothing) {
  g_fifo_calls = 0;
  RealtimeOutcome out;
  hwall::nodes::makeThisThreadRealtime(RealtimeRequest{0, false}, RealtimePermissions{}, refusingCalls(), out);
  EXPECT_EQ(g_fifo_calls, 0);
  EXPECT_TRUE(out.warnings.empty()) << out.warnings;
  EXPECT_FALSE(out.fifo);
}

TEST(Realtime, MemoryIsNotLockedUnderAFiniteLimitWithoutCapIpcLock) {
  g_lock_calls = 0;
  RealtimePermissions p;
  p.memlock_limit_bytes = 8192 * 1024;
  RealtimeOutcome out;
  hwall::nodes::lockProcessMemory(RealtimeRequest{80, true}, p, refusingCalls(), out);
  EXPECT_EQ(g_lock_calls, 0);  // MCL_FUTURE under a finite limit would make later allocations fail
  EXPECT_FALSE(out.memory_locked);
  EXPECT_TRUE(contains(out.warnings, "RLIMIT_MEMLOCK is 8192 kB")) << out.warnings;
  EXPECT_TRUE(contains(out.warnings, "CAP_IPC_LOCK")) << out.warnings;
}

TEST(Realtime, AFailedMlockallIsAWarning) {
  g_lock_calls = 0;
  RealtimePermissions p;
  p.cap_ipc_lock = true;
  RealtimeOutcome out;
  hwall::nodes::lockProcessMemory(RealtimeRequest{80, true}, p, refusingCalls(), out);
  EXPECT_EQ(g_lock_calls, 1);
  EXPECT_FALSE(out.memory_locked);
  EXPECT_TRUE(contains(out.warnings, "mlockall failed")) << out.warnings;
  // Not asked: not tried.
  g_lock_calls = 0;
  RealtimeOutcome none;
  hwall::nodes::lockProcessMemory(RealtimeRequest{80, false}, p, refusingCalls(), none);
  EXPECT_EQ(g_lock_calls, 0);
  EXPECT_TRUE(none.warnings.empty());
}

// The real system calls on a thread without CAP_SYS_NICE and CAP_IPC_LOCK (capabilities are
// per thread) and RLIMIT_RTPRIO 0: the kernel refuses SCHED_FIFO and the thread runs on
// SCHED_OTHER, as the node does without root or rtprio.
TEST(Realtime, RealRefusalWithoutPermission) {
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_RTPRIO, &saved), 0);
  rlimit none = saved;
  none.rlim_cur = 0;
  ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &none), 0);
  RealtimeOutcome out;
  RealtimePermissions seen;
  std::pair<int, int> policy{-1, -1};
  bool dropped = false;
  std::thread worker([&] {
    __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
    __user_cap_data_struct data[2]{};
    if (syscall(SYS_capget, &header, data) != 0) return;
    for (int cap : {CAP_SYS_NICE, CAP_IPC_LOCK}) data[cap / 32].effective &= ~(1u << (cap % 32));
    dropped = syscall(SYS_capset, &header, data) == 0;
    seen = hwall::nodes::readRealtimePermissions();
    hwall::nodes::makeThisThreadRealtime(RealtimeRequest{80, true}, seen, RealtimeCalls{}, out);
    policy = threadPolicy();
  });
  worker.join();
  ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &saved), 0);
  ASSERT_TRUE(dropped);
  EXPECT_FALSE(seen.cap_sys_nice);
  EXPECT_FALSE(seen.cap_ipc_lock);
  EXPECT_EQ(seen.rtprio_limit, 0u);
  EXPECT_FALSE(out.fifo);
  EXPECT_TRUE(contains(out.warnings, "SCHED_FIFO priority 80 refused")) << out.warnings;
  EXPECT_EQ(policy.first, SCHED_OTHER);
}

// With the permissions this process has: what the outcome claims is what is in force.
TEST(Realtime, OutcomeMatchesThePolicyInForce) {
  RealtimeOutcome out;
  std::pair<int, int> policy{-1, -1};
  std::thread worker([&] {
    hwall::nodes::makeThisThreadRealtime(RealtimeRequest{1, false}, hwall::nodes::readRealtimePermissions(),
                                         RealtimeCalls{}, out);
    policy = threadPolicy();
  });
  worker.join();
  if (out.fifo) {
    EXPECT_EQ(policy.first, SCHED_FIFO);
    EXPECT_EQ(policy.second, 1);
    EXPECT_EQ(out.priority, 1);
    EXPECT_TRUE(out.warnings.empty()) << out.warnings;
  } else {
    EXPECT_EQ(policy.first, SCHED_OTHER);
    EXPECT_TRUE(contains(out.warnings, "refused")) << out.warnings;
  }
}

}  // namespace
