// What hwall_controller_node's 1 kHz thread does, without ROS (so that tests/cpp can run it
// under the allocation counter and against a second thread): per robot state, take what the
// other threads handed over (the newest prepared target, the newest user hand, a reset
// request), run the controller's update, and hand a status snapshot to the publisher thread
// when one is due. Every hand-over is lock-free and allocation-free (lock_free_handoff.hpp);
// the other threads prepare targets, answer the service, build and publish messages and log.
//
// Threads (each at most one): the control thread calls start() and step(); the target thread
// postTarget(); the user thread postUserHand(); the service thread requestReset() and
// resetReply(); the publisher thread popStatus() / waitForStatus(). Anyone may read the
// atomics (started(), lastState*(), targetsDropped()).
//
// Controller: HapticController's interface (start, update noexcept, applyTarget noexcept,
// setUserHand noexcept, resetFault, noteUpdateWork noexcept, status()); a template so that
// tests can put a recording fake behind it.
#pragma once

#include <semaphore.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <ctime>

#include <Eigen/Core>

#include "hwall/control/haptic_controller.hpp"
#include "lock_free_handoff.hpp"

namespace hwall::nodes {

// What the publisher thread gets: everything /hwall/status says, copied (fixed-size).
struct StatusSnapshot {
  hwall::control::ControllerStatus status;
  double t_s = 0.0;                    // state time of the tick it describes
  std::uint64_t targets_dropped = 0;   // targets overwritten before the control thread took them
  std::uint64_t statuses_dropped = 0;  // snapshots the publisher thread was too slow for
  bool first = false;                  // the snapshot of start()
};

enum class ResetOutcome : std::uint8_t {
  kReset,         // left SAFE_STOP: the board holds where it is
  kNotInSafeStop, // nothing to reset
  kStillUnsafe,   // the last state was bad: still SAFE_STOP
};

struct ResetReply {
  ResetOutcome outcome = ResetOutcome::kNotInSafeStop;
  hwall::control::Mode mode = hwall::control::Mode::kIdle;    // at the time of the request
  hwall::control::Fault fault = hwall::control::Fault::kNone;
};

template <class Controller, class Prepared>
class ControlLoop {
 public:
  // 64 snapshots: at 100 Hz of status, 0.64 s the publisher thread may fall behind before a
  // snapshot is dropped (counted).
  static constexpr std::size_t kStatusCapacity = 64;

  // status_period_s: a snapshot at most this often in state time (plus one on each change
  // of mode). The controller must outlive the loop.
  ControlLoop(Controller& controller, double status_period_s) : controller_(controller), status_period_s_(status_period_s) {
    sem_init(&status_ready_, 0, 0);
  }
  ~ControlLoop() { sem_destroy(&status_ready_); }
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  // --- control thread ---------------------------------------------------------------
  // The first good state (Controller::start throws std::invalid_argument on a bad one). Once,
  // before the torque stream: it may allocate.
  void start(const hwall::control::RobotState& state, std::int64_t wall_ns) {
    controller_.start(state);
    next_status_s_ = state.t_s + status_period_s_;  // this start's status is the first
    noteState(state.t_s, wall_ns);
    started_.store(true, std::memory_order_release);
    pushStatus(state.t_s, true);
  }

  // One tick: the torque command for the next period. Does not allocate, lock or throw
  // (the controller's update and applyTarget are noexcept and allocation-free; every
  // hand-over here is a fixed number of atomic operations and copies of fixed-size values).
  const Eigen::VectorXd& step(const hwall::control::RobotState& state, std::int64_t wall_ns) noexcept {
    noteState(state.t_s, wall_ns);
    if (const hwall::control::UserHand* hand = hands_.take()) controller_.setUserHand(*hand);
    if (const Prepared* target = targets_.take()) controller_.applyTarget(*target, state.t_s);
    answerReset();
    const Eigen::VectorXd& tau_Nm = controller_.update(state);
    const hwall::control::Mode mode = controller_.status().mode;
    if (state.t_s >= next_status_s_ || mode != last_mode_) {
      next_status_s_ = std::max(next_status_s_ + status_period_s_, state.t_s);
      pushStatus(state.t_s, false);
    }
    return tau_Nm;
  }

  // The tick's measured work (the caller's clock: from the state's arrival to the command's
  // publication), for the controller's deadline monitor.
  void noteWork(double work_s) noexcept { controller_.noteUpdateWork(work_s); }

  // --- target thread ----------------------------------------------------------------
  // The newest wins: a target not yet taken by the control thread is replaced (counted).
  void postTarget(const Prepared& prepared) {
    targets_.back() = prepared;
    if (targets_.publish()) targets_dropped_.fetch_add(1, std::memory_order_relaxed);
  }

  // --- user thread ------------------------------------------------------------------
  void postUserHand(const hwall::control::UserHand& hand) noexcept {
    hands_.back() = hand;
    hands_.publish();  // an older hand is worth nothing: not counted
  }

  // --- service thread ---------------------------------------------------------------
  // Asks the control thread to leave SAFE_STOP at its next tick; returns the request's number.
  std::uint64_t requestReset() noexcept { return reset_requested_.fetch_add(1, std::memory_order_acq_rel) + 1; }
  // The reply to request `request`, once the control thread has answered it.
  bool resetReply(std::uint64_t request, ResetReply& reply) const noexcept {
    if (reset_answered_.load(std::memory_order_acquire) < request) return false;
    reply = reset_reply_;
    return true;
  }

  // --- publisher thread -------------------------------------------------------------
  bool popStatus(StatusSnapshot& out) noexcept { return statuses_.pop(out); }
  // Waits up to timeout_ns (monotonic clock) for the control thread to push a snapshot.
  void waitForStatus(std::int64_t timeout_ns) noexcept {
    timespec deadline{};
    clock_gettime(CLOCK_MONOTONIC, &deadline);
    const std::int64_t ns = deadline.tv_nsec + timeout_ns;
    deadline.tv_sec += static_cast<time_t>(ns / 1000000000);
    deadline.tv_nsec = static_cast<long>(ns % 1000000000);
    while (sem_clockwait(&status_ready_, CLOCK_MONOTONIC, &deadline) != 0 && errno == EINTR) {
    }
  }

  // --- anyone -------------------------------------------------------------------------
  bool started() const noexcept { return started_.load(std::memory_order_acquire); }
  double lastStateTime_s() const noexcept { return last_state_t_s_.load(std::memory_order_acquire); }
  std::int64_t lastStateWall_ns() const noexcept { return last_state_wall_ns_.load(std::memory_order_acquire); }
  std::uint64_t targetsDropped() const noexcept { return targets_dropped_.load(std::memory_order_relaxed); }
  std::uint64_t statusesDropped() const noexcept { return statuses_dropped_.load(std::memory_order_relaxed); }

 private:
  void noteState(double t_s, std::int64_t wall_ns) noexcept {
    last_state_t_s_.store(t_s, std::memory_order_release);
    last_state_wall_ns_.store(wall_ns, std::memory_order_release);
  }

  void answerReset() noexcept {
    const std::uint64_t request = reset_requested_.load(std::memory_order_acquire);
    if (request == reset_answered_seen_) return;
    reset_answered_seen_ = request;
    const hwall::control::ControllerStatus& before = controller_.status();
    ResetReply reply;
    reply.mode = before.mode;
    reply.fault = before.fault;
    if (before.mode != hwall::control::Mode::kSafeStop)
      reply.outcome = ResetOutcome::kNotInSafeStop;
    else
      reply.outcome = controller_.resetFault() ? ResetOutcome::kReset : ResetOutcome::kStillUnsafe;
    reset_reply_ = reply;
    reset_answered_.store(request, std::memory_order_release);
  }

  void pushStatus(double t_s, bool first) noexcept {
    snapshot_.status = controller_.status();
    last_mode_ = snapshot_.status.mode;
    snapshot_.t_s = t_s;
    snapshot_.targets_dropped = targets_dropped_.load(std::memory_order_relaxed);
    snapshot_.statuses_dropped = statuses_dropped_.load(std::memory_order_relaxed);
    snapshot_.first = first;
    if (statuses_.push(snapshot_))
      sem_post(&status_ready_);  // async-signal-safe: a futex wake at most, no allocation
    else
      statuses_dropped_.fetch_add(1, std::memory_order_relaxed);
  }

  Controller& controller_;
  const double status_period_s_;
  // The control thread's own.
  double next_status_s_ = 0.0;
  hwall::control::Mode last_mode_ = hwall::control::Mode::kIdle;
  std::uint64_t reset_answered_seen_ = 0;
  StatusSnapshot snapshot_;
  ResetReply reset_reply_;  // written before reset_answered_ is released
  // Hand-overs.
  LatestValue<Prepared> targets_;
  LatestValue<hwall::control::UserHand> hands_;
  SpscRing<StatusSnapshot, kStatusCapacity> statuses_;
  sem_t status_ready_{};
  std::atomic<std::uint64_t> reset_requested_{0};
  std::atomic<std::uint64_t> reset_answered_{0};
  std::atomic<std::uint64_t> targets_dropped_{0};
  std::atomic<std::uint64_t> statuses_dropped_{0};
  std::atomic<bool> started_{false};
  std::atomic<double> last_state_t_s_{0.0};
  std::atomic<std::int64_t> last_state_wall_ns_{0};
};

}  // namespace hwall::nodes
