// Real-time set-up of a node's control thread (docs/nodes.md, "Real-time scheduling"):
// SCHED_FIFO at a configured priority, all memory locked (mlockall) and the thread's stack
// pre-faulted, each when the process is permitted, and otherwise a warning that says what was
// refused, why, and how to grant it; the node runs on (SCHED_OTHER, pageable memory) unless it
// is told that real time is required. ROS-free, so that the fallback is tested
// (tests/cpp/test_realtime.cpp). Called before the torque stream starts: it may allocate.
//
// Permissions (Linux): SCHED_FIFO needs CAP_SYS_NICE or RLIMIT_RTPRIO >= the priority (and,
// in a cgroup with a real-time budget, a budget for the group). mlockall(MCL_FUTURE) is only
// asked for when the process may lock without bound (CAP_IPC_LOCK or RLIMIT_MEMLOCK
// unlimited): under a finite limit every later mmap and heap growth past it would fail,
// i.e. the node would die of its first large allocation instead of paging.
#pragma once

#include <linux/capability.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

namespace hwall::nodes {

// SCHED_FIFO priorities a control thread may ask for: 1 .. 98. 99 is left to the kernel's own
// per-CPU threads (migration, watchdog), which must preempt a runaway control thread.
constexpr int kMinFifoPriority = 1;
constexpr int kMaxFifoPriority = 98;
// Stack pre-faulted on the control thread: far above what update() and roscpp's callback use
// (a few kB), small against the thread's 8 MB.
constexpr std::size_t kPrefaultStackBytes = 256 * 1024;

struct RealtimeRequest {
  int priority = 0;          // SCHED_FIFO priority of the control thread; 0: SCHED_OTHER, nothing asked
  bool lock_memory = true;   // mlockall(MCL_CURRENT | MCL_FUTURE) when permitted
};

// What the calling thread may do (capabilities are per thread, limits per process).
struct RealtimePermissions {
  bool cap_sys_nice = false;
  bool cap_ipc_lock = false;
  rlim_t rtprio_limit = 0;         // RLIMIT_RTPRIO (soft)
  rlim_t memlock_limit_bytes = 0;  // RLIMIT_MEMLOCK (soft), RLIM_INFINITY if unlimited
};

inline RealtimePermissions readRealtimePermissions() {
  RealtimePermissions p;
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2]{};
  if (syscall(SYS_capget, &header, data) == 0) {
    const auto has = [&](int cap) { return (data[cap / 32].effective & (1u << (cap % 32))) != 0; };
    p.cap_sys_nice = has(CAP_SYS_NICE);
    p.cap_ipc_lock = has(CAP_IPC_LOCK);
  }
  rlimit limit{};
  if (getrlimit(RLIMIT_RTPRIO, &limit) == 0) p.rtprio_limit = limit.rlim_cur;
  if (getrlimit(RLIMIT_MEMLOCK, &limit) == 0) p.memlock_limit_bytes = limit.rlim_cur;
  return p;
}

// The system calls, replaceable by tests. Each returns 0 or an errno value.
struct RealtimeCalls {
  int (*set_fifo)(int priority) = [](int priority) -> int {
    sched_param param{};
    param.sched_priority = priority;
    return pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  };
  int (*lock_all)() = []() -> int { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; };
};

struct RealtimeOutcome {
  bool memory_locked = false;
  bool fifo = false;
  int priority = 0;        // the FIFO priority in force (0: SCHED_OTHER)
  std::string warnings;    // one line per refusal, empty when all asked for was granted
  std::string summary;     // one line: what is in force
};

inline std::string limitText(rlim_t limit, rlim_t unit) {
  if (limit == RLIM_INFINITY) return "unlimited";
  return std::to_string(static_cast<unsigned long long>(limit / unit));
}

// Process-wide, once, from main before the big allocations (model, map): mlockall when
// permitted. After a successful lock, freed heap is kept (no trim, no mmap'ed chunks) so that
// it stays locked and a later allocation does not fault a fresh page in.
inline void lockProcessMemory(const RealtimeRequest& request, const RealtimePermissions& p, const RealtimeCalls& calls,
                              RealtimeOutcome& out) {
  if (!request.lock_memory) return;
  if (!p.cap_ipc_lock && p.memlock_limit_bytes != RLIM_INFINITY) {
    out.warnings += "memory not locked: RLIMIT_MEMLOCK is " + limitText(p.memlock_limit_bytes, 1024) +
                    " kB and the process lacks CAP_IPC_LOCK (locking all future pages under a finite limit would make "
                    "allocations fail once it is reached); page faults may delay a tick. Grant it with `ulimit -l "
                    "unlimited` (memlock in /etc/security/limits.conf) or CAP_IPC_LOCK\n";
    return;
  }
  const int error = calls.lock_all();
  if (error != 0) {
    out.warnings += std::string("memory not locked: mlockall failed (") + std::strerror(error) +
                    "); page faults may delay a tick\n";
    return;
  }
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  out.memory_locked = true;
}

// On the control thread itself, before its first tick: SCHED_FIFO at request.priority when
// permitted, then the stack pre-faulted (locked too when the memory is).
inline void makeThisThreadRealtime(const RealtimeRequest& request, const RealtimePermissions& p,
                                   const RealtimeCalls& calls, RealtimeOutcome& out) {
  if (request.priority > 0) {
    const int error = calls.set_fifo(request.priority);
    if (error == 0) {
      out.fifo = true;
      out.priority = request.priority;
    } else {
      out.warnings += "control thread not real-time: SCHED_FIFO priority " + std::to_string(request.priority) +
                      " refused (" + std::strerror(error) + "; RLIMIT_RTPRIO " + limitText(p.rtprio_limit, 1) +
                      (p.cap_sys_nice ? ", CAP_SYS_NICE held: a cgroup without a real-time budget?"
                                      : ", no CAP_SYS_NICE") +
                      "); it runs SCHED_OTHER and any process may preempt a tick. Grant it with `ulimit -r " +
                      std::to_string(request.priority) + "` (rtprio in /etc/security/limits.conf) or CAP_SYS_NICE\n";
    }
  }
  // Touch every page of the stack the thread may use, so that no tick faults one in.
  volatile unsigned char* stack = static_cast<volatile unsigned char*>(alloca(kPrefaultStackBytes));
  for (std::size_t i = 0; i < kPrefaultStackBytes; i += 4096) stack[i] = 0;
  stack[kPrefaultStackBytes - 1] = 0;
  char line[200];
  std::snprintf(line, sizeof line, "control thread %s, memory %s, %zu kB of stack pre-faulted",
                out.fifo ? ("SCHED_FIFO priority " + std::to_string(out.priority)).c_str() : "SCHED_OTHER",
                out.memory_locked ? "locked (mlockall)" : "not locked", kPrefaultStackBytes / 1024);
  out.summary = line;
}

}  // namespace hwall::nodes
