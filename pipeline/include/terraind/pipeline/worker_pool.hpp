// A fixed pool of worker threads for the perception path (DESIGN.md "Threads and buffers"):
// threads are started once at construction, a job runs on every thread of the pool (the caller
// is thread 0), and the job may split its work into phases with barrier(). No allocation, no
// lock and no std::function per run; there is no global pool: the owner passes it where needed.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace terraind {

class WorkerPool {
 public:
  /// Starts threads - 1 workers (threads >= 1; smaller values are taken as 1).
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  WorkerPool(WorkerPool&&) = delete;
  WorkerPool& operator=(WorkerPool&&) = delete;

  /// Number of threads a job runs on, the caller included.
  [[nodiscard]] int size() const noexcept { return size_; }

  /// Runs job(thread_index) on every thread, thread_index 0..size()-1 (0 is the caller), and
  /// returns when all have finished. The job must not throw. Only one run at a time.
  template <class Job>
  void run(Job& job) {
    run_raw(&invoke<Job>, &job);
  }

  /// Waits until every thread of the pool has reached this barrier. Only inside a job, and
  /// every thread must call it the same number of times.
  void barrier() noexcept;

 private:
  using Fn = void (*)(void*, int);
  template <class Job>
  static void invoke(void* ctx, int thread) {
    (*static_cast<Job*>(ctx))(thread);
  }
  void run_raw(Fn fn, void* ctx);
  void worker_main(int index);

  int size_ = 1;
  std::vector<std::thread> threads_;
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
  alignas(64) std::atomic<std::uint32_t> epoch_{0};
  alignas(64) std::atomic<int> pending_{0};
  alignas(64) std::atomic<int> barrier_count_{0};
  alignas(64) std::atomic<std::uint32_t> barrier_generation_{0};
  alignas(64) std::atomic<bool> stop_{false};
};

}  // namespace terraind
