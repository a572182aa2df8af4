// cpp/nodes/lock_free_handoff.hpp: the semantics (newest wins, drops counted; FIFO, bounded),
// no allocation on the consumer's side, and two-thread stress runs that would show a torn
// value, a lost value, a duplicate or a value out of order.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <thread>

#include "hwall/testing/count_allocations.hpp"
#include "lock_free_handoff.hpp"

namespace {

using hwall::nodes::LatestValue;
using hwall::nodes::SpscRing;

// A value whose parts must agree: a torn read (half old, half new) breaks consistent().
struct Payload {
  std::uint64_t seq = 0;
  std::array<std::uint64_t, 15> copies{};  // each = seq: 128 bytes in all, two cache lines
  void set(std::uint64_t s) {
    seq = s;
    copies.fill(s);
  }
  bool consistent() const {
    for (std::uint64_t c : copies)
      if (c != seq) return false;
    return true;
  }
};

TEST(LatestValue, NothingUntilPublishedThenTheNewestOnce) {
  LatestValue<int> box;
  EXPECT_EQ(box.take(), nullptr);
  box.back() = 1;
  EXPECT_FALSE(box.publish());
  const int* v = box.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 1);
  EXPECT_EQ(box.take(), nullptr);  // taken once
}

TEST(LatestValue, NewestWinsAndTheProducerLearnsOfEachDrop) {
  LatestValue<int> box;
  int dropped = 0;
  for (int i = 1; i <= 5; ++i) {
    box.back() = i;
    dropped += box.publish() ? 1 : 0;
  }
  EXPECT_EQ(dropped, 4);
  const int* v = box.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 5);
  box.back() = 6;
  EXPECT_FALSE(box.publish());  // 5 was taken: nothing dropped
  EXPECT_EQ(*box.take(), 6);
}

TEST(LatestValue, TheTakenValueStaysWhileTheProducerGoesOn) {
  LatestValue<int> box;
  box.back() = 1;
  box.publish();
  const int* v = box.take();
  for (int i = 2; i < 10; ++i) {
    box.back() = i;
    box.publish();
  }
  EXPECT_EQ(*v, 1);
  EXPECT_EQ(*box.take(), 9);
}

TEST(LatestValue, TakeDoesNotAllocate) {
  LatestValue<Payload> box;
  box.back().set(7);
  box.publish();
  g_allocations = 0;
  g_count_allocations = true;
  const Payload* v = box.take();
  const Payload* none = box.take();
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(v->seq, 7u);
  EXPECT_EQ(none, nullptr);
}

TEST(LatestValue, TwoThreadStressNoTearingInOrderEveryValueTakenOrCountedDropped) {
  constexpr std::uint64_t kValues = 200000;
  LatestValue<Payload> box;
  std::uint64_t dropped = 0;
  std::thread producer([&] {
    for (std::uint64_t s = 1; s <= kValues; ++s) {
      box.back().set(s);
      if (box.publish()) ++dropped;
    }
  });
  std::uint64_t last = 0, taken = 0, torn = 0, out_of_order = 0;
  while (last < kValues) {
    const Payload* v = box.take();
    if (!v) continue;
    ++taken;
    if (!v->consistent()) ++torn;
    if (v->seq <= last) ++out_of_order;
    last = v->seq;
  }
  producer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(last, kValues);              // the newest is always delivered
  EXPECT_EQ(taken + dropped, kValues);   // nothing lost without being counted
}

TEST(SpscRing, FifoBoundedAndEmpty) {
  SpscRing<int, 3> ring;
  int out = 0;
  EXPECT_FALSE(ring.pop(out));
  EXPECT_TRUE(ring.push(1));
  EXPECT_TRUE(ring.push(2));
  EXPECT_TRUE(ring.push(3));
  EXPECT_FALSE(ring.push(4));  // full: refused, not overwritten
  ASSERT_TRUE(ring.pop(out));
  EXPECT_EQ(out, 1);
  EXPECT_TRUE(ring.push(5));
  for (int expected : {2, 3, 5}) {
    ASSERT_TRUE(ring.pop(out));
    EXPECT_EQ(out, expected);
  }
  EXPECT_FALSE(ring.pop(out));
}

TEST(SpscRing, PushAndPopDoNotAllocate) {
  SpscRing<Payload, 8> ring;
  Payload p, out;
  p.set(3);
  g_allocations = 0;
  g_count_allocations = true;
  const bool pushed = ring.push(p);
  const bool popped = ring.pop(out);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(pushed && popped);
  EXPECT_EQ(out.seq, 3u);
}

TEST(SpscRing, TwoThreadStressEveryValueOnceInOrderUntorn) {
  constexpr std::uint64_t kValues = 50000;
  SpscRing<Payload, 16> ring;
  std::thread producer([&] {
    Payload p;
    for (std::uint64_t s = 1; s <= kValues; ++s) {
      p.set(s);
      while (!ring.push(p)) {  // full: the producer retries (the node counts instead)
        std::this_thread::yield();  // two cores shared by many: let the consumer run
      }
    }
  });
  std::uint64_t expected = 1, bad = 0;
  Payload out;
  while (expected <= kValues) {
    if (!ring.pop(out)) {
      std::this_thread::yield();
      continue;
    }
    if (!out.consistent() || out.seq != expected) ++bad;
    expected = out.seq + 1;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_FALSE(ring.pop(out));  // nothing extra
}

}  // namespace
