// Hand-overs between one producer thread and the 1 kHz control thread, without a lock and
// without allocating: the control thread must never wait for a thread that the scheduler
// may have parked, nor call malloc (which may take a lock). No ROS here (tests/cpp tests it).
//
//   LatestValue<T>   newest wins: a triple buffer. The producer fills back() and publish()es;
//                    the consumer take()s the newest published value, or nothing if none is
//                    new since its last take. Values published and overwritten before the
//                    consumer took them are dropped (publish() says so, so the producer can
//                    count them). Used for targets and the user's hand.
//   SpscRing<T, N>   every value, in order, up to N waiting: push() fails when full (the
//                    producer counts it), pop() fails when empty. Used for the status
//                    snapshots the control thread hands to the publisher thread.
//
// Both are wait-free on both sides: a fixed number of atomic operations per call, each T
// copied by assignment (the consumer's side of LatestValue copies nothing: it reads in place).
// Exactly one producer thread and one consumer thread each; any T that is copy-assignable.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace hwall::nodes {

// 64: a cache line on x86-64 and most ARM cores; keeps the producer's and the consumer's
// atomics apart so that one's writes do not invalidate the other's line.
inline constexpr std::size_t kCacheLine = 64;

template <class T>
class LatestValue {
 public:
  // Producer: the buffer to fill; it stays the producer's until publish().
  T& back() noexcept { return buffers_[back_]; }
  // Producer: makes back() the newest value. Returns true if the value it replaces had not
  // been taken (it is dropped: newest wins).
  bool publish() noexcept {
    const std::uint8_t previous = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
    return (previous & kFresh) != 0;
  }
  // Consumer: the newest value published since the last take(), or nullptr. The pointer
  // stays valid (and the value unchanged) until the consumer's next take().
  const T* take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return nullptr;
    const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    return &buffers_[front_];
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> buffers_{};
  alignas(kCacheLine) std::atomic<std::uint8_t> middle_{1};  // index | kFresh; starts not fresh
  alignas(kCacheLine) std::uint8_t back_ = 0;                // the producer's
  alignas(kCacheLine) std::uint8_t front_ = 2;               // the consumer's
};

template <class T, std::size_t N>
class SpscRing {
  static_assert(N > 0, "SpscRing needs room for at least one value");

 public:
  static constexpr std::size_t capacity() noexcept { return N; }

  // Producer: false (and nothing stored) when N values are waiting.
  bool push(const T& value) noexcept(noexcept(std::declval<T&>() = value)) {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == N) return false;
    slots_[head % N] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  // Consumer: the oldest waiting value into `out`; false when none.
  bool pop(T& out) noexcept(noexcept(out = std::declval<const T&>())) {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (head_.load(std::memory_order_acquire) == tail) return false;
    out = slots_[tail % N];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

 private:
  std::array<T, N> slots_{};
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // values pushed (the producer's)
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // values popped (the consumer's)
};

}  // namespace hwall::nodes
