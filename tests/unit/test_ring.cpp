// SpscRing: element lifetimes (a type that counts constructions and destructions) and a
// two-thread stress run that must lose and duplicate nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "terraind/pipeline/spsc_ring.hpp"

using terraind::SpscRing;

namespace {

struct Tracked {
  static inline int alive = 0;
  static inline int constructed = 0;
  static inline int destroyed = 0;
  int value = -1;
  Tracked() noexcept { ++alive; ++constructed; }
  explicit Tracked(int v) noexcept : value(v) { ++alive; ++constructed; }
  Tracked(const Tracked& o) noexcept : value(o.value) { ++alive; ++constructed; }
  Tracked(Tracked&& o) noexcept : value(o.value) { o.value = -2; ++alive; ++constructed; }
  Tracked& operator=(const Tracked&) noexcept = default;
  Tracked& operator=(Tracked&&) noexcept = default;
  ~Tracked() { --alive; ++destroyed; }
  static void reset() { alive = constructed = destroyed = 0; }
};

}  // namespace

TEST(SpscRing, ConstructsNothingUntilPushedAndDestroysWhatIsLeft) {
  Tracked::reset();
  {
    SpscRing<Tracked> ring(4);
    EXPECT_EQ(ring.capacity(), 4U);
    EXPECT_EQ(Tracked::constructed, 0);  // storage is raw: no element built up front
    EXPECT_TRUE(ring.try_emplace(1));
    EXPECT_TRUE(ring.try_push(Tracked(2)));  // temporary + moved-in copy
    EXPECT_EQ(Tracked::alive, 2);
    Tracked out;
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out.value, 1);
    EXPECT_EQ(Tracked::alive, 2);  // `out` and the one still queued
  }
  // The queued element was destroyed with the ring; `out` went out of scope too.
  EXPECT_EQ(Tracked::alive, 0);
  EXPECT_EQ(Tracked::constructed, Tracked::destroyed);
}

TEST(SpscRing, FullRingRefusesTheNewestAndKeepsOrder) {
  Tracked::reset();
  SpscRing<Tracked> ring(3);
  EXPECT_TRUE(ring.try_emplace(10));
  EXPECT_TRUE(ring.try_emplace(11));
  EXPECT_TRUE(ring.try_emplace(12));
  const int before = Tracked::constructed;
  EXPECT_FALSE(ring.try_emplace(13));            // full: the newest is refused...
  EXPECT_EQ(Tracked::constructed, before);        // ...without constructing anything
  EXPECT_DOUBLE_EQ(ring.fill_ratio(), 1.0);
  Tracked out;
  for (int want : {10, 11, 12}) {
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out.value, want);
  }
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(out.value, 12);  // a failed pop leaves `out` as it was
  EXPECT_TRUE(ring.empty());
}

TEST(SpscRing, ClaimPublishAndFrontPopWorkInPlace) {
  Tracked::reset();
  SpscRing<Tracked> ring(2);
  Tracked* slot = ring.try_claim();
  ASSERT_NE(slot, nullptr);
  slot->value = 7;
  EXPECT_EQ(ring.front(), nullptr);  // not visible before publish()
  ring.publish();
  Tracked* second = ring.try_claim();
  ASSERT_NE(second, nullptr);
  ring.unclaim();                    // given back, destroyed, not visible
  EXPECT_EQ(ring.size(), 1U);
  Tracked* f = ring.front();
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->value, 7);
  ring.pop();
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_EQ(Tracked::alive, 0);
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<int> ring(5);
  int next_in = 0;
  int next_out = 0;
  for (int round = 0; round < 1000; ++round) {
    const int n = 1 + round % 5;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(ring.try_push(next_in++));
    for (int i = 0; i < n; ++i) {
      int v = -1;
      ASSERT_TRUE(ring.try_pop(v));
      ASSERT_EQ(v, next_out++);
    }
  }
  EXPECT_TRUE(ring.empty());
}

TEST(SpscRing, TwoThreadStressLosesAndDuplicatesNothing) {
  constexpr std::uint64_t kItems = 2'000'000;
  SpscRing<std::uint64_t> ring(64);  // small, so both the full and the empty path are hit often
  std::atomic<std::uint64_t> full_hits{0};
  std::thread producer([&] {
    std::uint64_t full = 0;
    for (std::uint64_t i = 0; i < kItems;) {
      if (ring.try_push(i)) {
        ++i;
      } else {
        ++full;
      }
    }
    full_hits = full;
  });
  std::vector<std::uint8_t> seen(kItems, 0);
  std::uint64_t expected = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t received = 0;
  while (received < kItems) {
    std::uint64_t v = 0;
    if (!ring.try_pop(v)) continue;
    ASSERT_LT(v, kItems);
    if (v != expected) ++out_of_order;
    expected = v + 1;
    ++seen[v];
    ++received;
  }
  producer.join();
  EXPECT_EQ(out_of_order, 0U);
  std::uint64_t missing = 0;
  std::uint64_t duplicated = 0;
  for (auto s : seen) {
    if (s == 0) ++missing;
    if (s > 1) ++duplicated;
  }
  EXPECT_EQ(missing, 0U);
  EXPECT_EQ(duplicated, 0U);
  std::uint64_t extra = 0;
  EXPECT_FALSE(ring.try_pop(extra));
  // Not a correctness condition, but the test is only meaningful when the ring filled up.
  RecordProperty("producer_full_hits", std::to_string(full_hits.load()));
}
