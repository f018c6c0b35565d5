// A fixed pool of worker threads for the perception path (DESIGN.md "Threads and buffers"):
// threads are started once at construction; no allocation, no lock and no std::function per
// run; there is no global pool: the owner passes it where needed. Two ways to run a job:
//  - run(): the job runs on every thread of the pool (the caller is thread 0) and may split
//    its work into phases with barrier(). Simple, but every phase waits for the slowest
//    thread, and on a loaded machine for a thread the kernel has not scheduled.
//  - run_shared(): the job runs on the caller and on those workers that are free to join
//    while the caller is still inside it. The job claims its pieces of work from counters of
//    its own, so that the caller alone finishes it if no worker comes; a worker that wakes too
//    late finds the job closed and goes back to sleep, so it delays nothing.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace terraind {

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

/// An atomic word that threads wait on, with a count of the threads asleep on it, so that a
/// change makes the futex system call only when somebody sleeps. (libstdc++'s notify_all calls
/// the kernel whenever any thread waits on an address of the same hash bucket: every phase of
/// the sampler would pay for the idle pool worker asleep on the pool's epoch.)
///
/// Changing it: store / fetch_add / ... on `value`, then notify(). The waiter counts itself
/// asleep before it reads the value for the last time; notify() reads the count after the
/// change. Both sides put a sequentially consistent fence between the two accesses, so either
/// the waiter sees the change or notify() sees the waiter (and the futex wait itself rechecks
/// the value, so a notify between the waiter's read and its sleep is not lost).
template <class T>
class WaitWord {
 public:
  WaitWord() = default;
  explicit WaitWord(T v) : value(v) {}

  std::atomic<T> value{};

  void notify() noexcept {
    std::atomic_thread_fence(std::memory_order_seq_cst);
    if (sleepers_.load(std::memory_order_relaxed) > 0) value.notify_all();
  }

  /// Waits until done(value) holds: spins a little (a phase of the sampler lasts microseconds,
  /// so a short spin saves the futex round trip), then sleeps in the kernel, so that a partner
  /// the scheduler has taken off a loaded machine does not cost a whole time slice of
  /// spinning. The value must change (and be notified) whenever done's answer may change.
  template <class Pred>
  void wait_until(Pred done) noexcept {
    constexpr int kSpinIterations = 1000;
    for (int i = 0; i < kSpinIterations; ++i) {
      if (done(value.load(std::memory_order_acquire))) return;
      cpu_relax();
    }
    sleepers_.fetch_add(1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_seq_cst);
    for (;;) {
      const T v = value.load(std::memory_order_acquire);
      if (done(v)) break;
      value.wait(v, std::memory_order_acquire);
    }
    sleepers_.fetch_sub(1, std::memory_order_relaxed);
  }

 private:
  std::atomic<int> sleepers_{0};
};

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
    run_raw(&invoke<Job>, &job, false);
  }

  /// Runs job(thread_index) on the caller (index 0) and on every worker that joins before the
  /// caller's own call returns (indices 1..size()-1, each at most once); returns when every
  /// thread that joined has left. The job must get all of its work done whichever threads
  /// run it, must not call barrier() and must not throw.
  template <class Job>
  void run_shared(Job& job) {
    run_raw(&invoke<Job>, &job, true);
  }

  /// Runs fn(index) once on each worker thread (indices 1..size()-1), not on the caller, and
  /// returns when all are done (thread settings such as priority and CPU set). Not inside a job.
  template <class Fn>
  void on_each_worker(Fn& fn) {
    auto job = [&fn](int thread) {
      if (thread != 0) fn(thread);
    };
    run(job);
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
  void run_raw(Fn fn, void* ctx, bool shared);
  void worker_main(int index);

  // gate_: run sequence number (high 32 bits), kOpen, and the number of workers inside the
  // job (low bits). A worker enters only by a compare-exchange on the gate of the very run it
  // was woken for, so a late worker can never read fn_/ctx_ of another run.
  static constexpr std::uint64_t kOpen = 1ULL << 31U;
  static constexpr std::uint64_t kInsideMask = kOpen - 1;

  int size_ = 1;
  std::vector<std::thread> threads_;
  Fn fn_ = nullptr;
  void* ctx_ = nullptr;
  std::uint32_t sequence_ = 0;
  bool shared_run_ = false;
  alignas(64) WaitWord<std::uint32_t> epoch_{0};
  alignas(64) WaitWord<std::uint64_t> gate_{0};
  alignas(64) WaitWord<int> joined_{0};
  alignas(64) std::atomic<int> barrier_count_{0};
  alignas(64) WaitWord<std::uint32_t> barrier_generation_{0};
  alignas(64) std::atomic<bool> stop_{false};
};

}  // namespace terraind
