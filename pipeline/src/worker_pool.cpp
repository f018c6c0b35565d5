#include "terraind/pipeline/worker_pool.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace terraind {
namespace {

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

// A barrier phase of the sampler lasts tens of microseconds, so a short spin saves the futex
// round trip; past the spin the thread sleeps in the kernel, so that a descheduled partner on
// a loaded 2-core machine does not cost a whole time slice of spinning.
constexpr int kSpinIterations = 4000;

template <class T, class Pred>
void spin_then_wait(const std::atomic<T>& a, Pred done) noexcept {
  for (int i = 0; i < kSpinIterations; ++i) {
    if (done(a.load(std::memory_order_acquire))) return;
    cpu_relax();
  }
  for (;;) {
    const T v = a.load(std::memory_order_acquire);
    if (done(v)) return;
    a.wait(v, std::memory_order_acquire);
  }
}

}  // namespace

WorkerPool::WorkerPool(int threads) : size_(threads < 1 ? 1 : threads) {
  threads_.reserve(static_cast<std::size_t>(size_ - 1));
  for (int i = 1; i < size_; ++i) threads_.emplace_back([this, i] { worker_main(i); });
}

WorkerPool::~WorkerPool() {
  stop_.store(true, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_release);
  epoch_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::run_raw(Fn fn, void* ctx) {
  if (size_ == 1) {
    fn(ctx, 0);
    return;
  }
  fn_ = fn;
  ctx_ = ctx;
  pending_.store(size_ - 1, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_release);  // publishes fn_, ctx_ and pending_
  epoch_.notify_all();
  fn(ctx, 0);
  spin_then_wait(pending_, [](int p) { return p == 0; });
}

void WorkerPool::worker_main(int index) {
  std::uint32_t seen = 0;
  for (;;) {
    spin_then_wait(epoch_, [seen](std::uint32_t e) { return e != seen; });
    seen = epoch_.load(std::memory_order_acquire);
    if (stop_.load(std::memory_order_relaxed)) return;
    fn_(ctx_, index);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_all();
  }
}

void WorkerPool::barrier() noexcept {
  if (size_ == 1) return;
  const std::uint32_t generation = barrier_generation_.load(std::memory_order_acquire);
  if (barrier_count_.fetch_add(1, std::memory_order_acq_rel) == size_ - 1) {
    // Last to arrive: reset the count before releasing the others (they read it only after
    // seeing the new generation).
    barrier_count_.store(0, std::memory_order_relaxed);
    barrier_generation_.fetch_add(1, std::memory_order_release);
    barrier_generation_.notify_all();
    return;
  }
  spin_then_wait(barrier_generation_, [generation](std::uint32_t g) { return g != generation; });
}

}  // namespace terraind
