// Stage histograms, quantiles, deadline misses and the consecutive-miss runs.
#include <gtest/gtest.h>

#include <cstdint>

#include "terraind/pipeline/stage_metrics.hpp"

using terraind::DurationHistogram;
using terraind::PipelineMetrics;
using terraind::ScopeTimer;
using terraind::Stage;
using terraind::StageStats;

TEST(StageMetrics, BucketsAreMonotoneAndCoverTheirSamples) {
  for (std::int64_t ns : {0LL, 1LL, 999LL, 1000LL, 1001LL, 65'000LL, 1'000'000LL, 67'000'000LL,
                          3'000'000'000LL}) {
    const int b = DurationHistogram::bucket_of(ns);
    EXPECT_GE(DurationHistogram::bucket_upper_ns(b), ns) << ns;
    if (b > 0) {
      EXPECT_LT(DurationHistogram::bucket_upper_ns(b - 1), ns) << ns;
    }
  }
  for (int b = 1; b < DurationHistogram::kBuckets; ++b) {
    EXPECT_GT(DurationHistogram::bucket_upper_ns(b), DurationHistogram::bucket_upper_ns(b - 1));
  }
}

TEST(StageMetrics, QuantilesWithinOneBucket) {
  DurationHistogram h;
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  // 1..1000 ms, one sample each: the p50 is 500 ms, p99 990 ms.
  for (int ms = 1; ms <= 1000; ++ms) h.record(static_cast<std::int64_t>(ms) * 1'000'000);
  EXPECT_EQ(h.count(), 1000U);
  EXPECT_EQ(h.max_ns(), 1'000'000'000);
  const double p50 = static_cast<double>(h.quantile_ns(0.5));
  const double p99 = static_cast<double>(h.quantile_ns(0.99));
  EXPECT_GE(p50, 500e6);
  EXPECT_LE(p50, 500e6 * 1.091);  // 2^(1/8): one bucket's width
  EXPECT_GE(p99, 990e6);
  EXPECT_LE(p99, 1000e6);         // capped at the largest sample
  EXPECT_EQ(h.quantile_ns(1.0), 1'000'000'000);
  EXPECT_EQ(h.sum_ns(), 500'500ULL * 1'000'000ULL);
}

TEST(StageMetrics, BudgetMissesAndLongestRun) {
  PipelineMetrics m;
  m.stage(Stage::EndToEnd).budget_ns = 67'000'000;
  // ok, miss, miss, miss, ok, miss, ok
  for (std::int64_t ms : {10, 70, 80, 90, 20, 100, 5}) {
    m.record_end_to_end(ms * 1'000'000, ms * 500'000);
  }
  EXPECT_EQ(m.stage(Stage::EndToEnd).misses.get(), 4U);
  EXPECT_EQ(m.miss_run_longest.get(), 3U);
  EXPECT_EQ(m.miss_run_current.get(), 0U);
  EXPECT_EQ(m.stage(Stage::EndToEnd).cpu.max_ns(), 50'000'000);
}

TEST(StageMetrics, ScopeTimerMeasuresCpuAndWall) {
  StageStats s;
  s.budget_ns = 1;  // everything misses
  {
    ScopeTimer t(s);
    volatile std::uint64_t x = 0;
    for (int i = 0; i < 2'000'000; ++i) x = x + static_cast<std::uint64_t>(i);
  }
  EXPECT_EQ(s.wall.count(), 1U);
  EXPECT_EQ(s.cpu.count(), 1U);
  EXPECT_GT(s.cpu.max_ns(), 0);
  EXPECT_GE(s.wall.max_ns(), s.cpu.max_ns() / 2);  // a busy loop: CPU about equal to wall
  EXPECT_EQ(s.misses.get(), 1U);

  terraind::StageAccumulator acc;
  for (int i = 0; i < 3; ++i) {
    ScopeTimer t(acc);
    volatile std::uint64_t y = 0;  // unsigned: the sum passes INT_MAX
    for (int k = 0; k < 100'000; ++k) y = y + static_cast<std::uint64_t>(k);
  }
  EXPECT_GT(acc.cpu_ns, 0);
  StageStats s2;
  EXPECT_FALSE(acc.commit(s2));  // no budget: never a miss
  EXPECT_EQ(s2.wall.count(), 1U);  // three scopes, one sample
  EXPECT_EQ(acc.wall_ns, 0);
}
