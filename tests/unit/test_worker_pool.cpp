// The sampler's fixed worker pool (worker_pool.hpp): every thread runs a run() job exactly
// once, barrier() separates phases, and run_shared() gets all work done exactly once whether
// or not the workers come, run after run (late workers must never touch a finished run).
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "terraind/pipeline/worker_pool.hpp"

namespace terraind {
namespace {

TEST(WorkerPool, RunUsesEveryThreadOnceAndBarrierSeparatesPhases) {
  for (const int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    ASSERT_EQ(pool.size(), threads);
    std::vector<int> slot(static_cast<std::size_t>(threads), -1);
    std::atomic<int> wrong{0};
    for (int round = 0; round < 200; ++round) {
      std::vector<int> seen(static_cast<std::size_t>(threads), 0);
      auto job = [&](int t) {
        ++seen[static_cast<std::size_t>(t)];
        for (int phase = 0; phase < 5; ++phase) {
          slot[static_cast<std::size_t>(t)] = round * 10 + phase;
          pool.barrier();
          // After the barrier every thread has written this phase's value...
          for (const int v : slot) wrong += v != round * 10 + phase ? 1 : 0;
          pool.barrier();  // ...and nobody overwrites it before all have read it.
        }
      };
      pool.run(job);
      for (const int s : seen) ASSERT_EQ(s, 1) << "threads " << threads;
    }
    EXPECT_EQ(wrong.load(), 0) << "threads " << threads;
  }
}

TEST(WorkerPool, RunSharedDoesAllWorkExactlyOnce) {
  WorkerPool pool(2);
  constexpr int kItems = 64;
  std::vector<std::atomic<int>> done(kItems);
  for (int round = 0; round < 2000; ++round) {
    std::atomic<int> next{0};
    for (auto& d : done) d.store(0);
    auto job = [&](int /*thread*/) {
      for (int i = next.fetch_add(1); i < kItems; i = next.fetch_add(1)) done[static_cast<std::size_t>(i)]++;
    };
    pool.run_shared(job);
    for (int i = 0; i < kItems; ++i) ASSERT_EQ(done[static_cast<std::size_t>(i)].load(), 1) << "round " << round;
  }
}

}  // namespace
}  // namespace terraind

// on_each_worker: once on every worker thread, never on the caller, each on its own thread.
TEST(WorkerPool, OnEachWorkerRunsOnceOnEveryWorkerThread) {
  for (const int n : {1, 2, 4}) {
    terraind::WorkerPool pool(n);
    std::vector<std::atomic<int>> calls(static_cast<std::size_t>(n));
    std::vector<std::thread::id> ids(static_cast<std::size_t>(n));
    auto fn = [&](int index) {
      calls[static_cast<std::size_t>(index)].fetch_add(1);
      ids[static_cast<std::size_t>(index)] = std::this_thread::get_id();
    };
    pool.on_each_worker(fn);
    EXPECT_EQ(calls[0].load(), 0) << n;
    for (int i = 1; i < n; ++i) {
      EXPECT_EQ(calls[static_cast<std::size_t>(i)].load(), 1) << n << " threads, worker " << i;
      EXPECT_NE(ids[static_cast<std::size_t>(i)], std::this_thread::get_id());
      for (int j = 1; j < i; ++j) EXPECT_NE(ids[static_cast<std::size_t>(i)], ids[static_cast<std::size_t>(j)]);
    }
  }
}
