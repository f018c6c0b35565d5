// Fixed-capacity single-producer / single-consumer ring (STYLE.md: rigtorp/SPSCQueue habits).
//
// - Capacity is set once at construction; the storage is allocated there and never again, so
//   push and pop never allocate, lock or wait.
// - The producer's and the consumer's index live on separate cache lines, and each side keeps a
//   cached copy of the other's index so that a push or pop touches the shared line only when its
//   cached view says the ring is full (or empty).
// - try_push / try_pop return [[nodiscard]] bool: a full ring is the caller's decision. Every
//   edge in terraind documents what it does then (docs/architecture.md, "Rings"):
//     packet ring (rx -> perception):   full => the NEWEST datagram is dropped and counted
//                                         (reason "ring_full"); rx never waits.
//     log ring (any -> telemetry):        full => the NEWEST record is dropped and counted.
//   The perception -> telemetry grid edge is not a ring but a TripleBuffer (triple_buffer.hpp):
//   there the newest grid OVERWRITES the oldest unread one, because only the latest matters.
//   A ring cannot overwrite its oldest element safely: with one producer and one consumer that
//   would need the producer to move the consumer's index, which breaks the SPSC contract.
// - Zero-copy use: the producer may fill a slot in place (try_claim ... publish) and the
//   consumer may read it in place (front ... pop), so 1.6 kB packet slots are never copied.
//
// Only the producer thread may call try_push / try_emplace / try_claim / publish; only the
// consumer thread may call try_pop / front / pop. size() and fill_ratio() may be called from any
// thread and give an approximate value.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace terraind {

/// Size of a cache line for keeping the two indices apart. 64 bytes on x86-64 and on the
/// Cortex-A cores of the robot computer; the standard constant is avoided because GCC warns
/// that its value may differ between compilations (-Winterference-size).
inline constexpr std::size_t kCacheLineBytes = 64;

template <typename T>
class SpscRing {
  static_assert(std::is_nothrow_destructible_v<T>, "ring elements must not throw on destruction");

 public:
  /// Allocates room for `capacity` elements (>= 1). Nothing is constructed yet.
  explicit SpscRing(std::size_t capacity) : slots_(capacity + 1) {
    if (capacity < 1) throw std::invalid_argument("SpscRing: capacity must be at least 1");
    // One slot stays empty so that "full" and "empty" differ without a shared counter.
    storage_ = std::allocator<T>().allocate(slots_);
  }

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  ~SpscRing() {
    // Destroy what is still queued. No other thread may use the ring any more.
    while (front() != nullptr) pop();
    std::allocator<T>().deallocate(storage_, slots_);
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return slots_ - 1; }

  /// Producer: copies or moves `v` in. False (and `v` untouched) when full.
  template <typename U>
  [[nodiscard]] bool try_push(U&& v) noexcept(std::is_nothrow_constructible_v<T, U&&>) {
    return try_emplace(std::forward<U>(v));
  }

  /// Producer: constructs an element in place. False when full.
  template <typename... Args>
  [[nodiscard]] bool try_emplace(Args&&... args) noexcept(
      std::is_nothrow_constructible_v<T, Args&&...>) {
    const std::size_t w = write_.load(std::memory_order_relaxed);
    const std::size_t next = w + 1 == slots_ ? 0 : w + 1;
    if (next == read_cache_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      if (next == read_cache_) return false;
    }
    ::new (static_cast<void*>(storage_ + w)) T(std::forward<Args>(args)...);
    write_.store(next, std::memory_order_release);
    return true;
  }

  /// Producer, zero-copy: a default-constructed element in the next free slot, or nullptr when
  /// full. Fill it, then publish() it; nothing is visible to the consumer before publish().
  /// A claimed slot that is not published must be released with unclaim() (it is destroyed).
  [[nodiscard]] T* try_claim() noexcept(std::is_nothrow_default_constructible_v<T>) {
    const std::size_t w = write_.load(std::memory_order_relaxed);
    const std::size_t next = w + 1 == slots_ ? 0 : w + 1;
    if (next == read_cache_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      if (next == read_cache_) return nullptr;
    }
    return ::new (static_cast<void*>(storage_ + w)) T();
  }
  /// Producer: makes the slot returned by the last try_claim() visible to the consumer.
  void publish() noexcept {
    const std::size_t w = write_.load(std::memory_order_relaxed);
    write_.store(w + 1 == slots_ ? 0 : w + 1, std::memory_order_release);
  }
  /// Producer: gives back the slot returned by the last try_claim() without publishing it.
  void unclaim() noexcept { storage_[write_.load(std::memory_order_relaxed)].~T(); }

  /// Consumer: moves the oldest element into `out`. False when empty.
  [[nodiscard]] bool try_pop(T& out) noexcept(std::is_nothrow_move_assignable_v<T>) {
    T* f = front();
    if (f == nullptr) return false;
    out = std::move(*f);
    pop();
    return true;
  }

  /// Consumer: the oldest element in place, or nullptr when empty.
  [[nodiscard]] T* front() noexcept {
    const std::size_t r = read_.load(std::memory_order_relaxed);
    if (r == write_cache_) {
      write_cache_ = write_.load(std::memory_order_acquire);
      if (r == write_cache_) return nullptr;
    }
    return std::launder(storage_ + r);
  }
  /// Consumer: destroys the oldest element. Only after front() returned non-null.
  void pop() noexcept {
    const std::size_t r = read_.load(std::memory_order_relaxed);
    storage_[r].~T();
    read_.store(r + 1 == slots_ ? 0 : r + 1, std::memory_order_release);
  }

  /// Approximate number of queued elements (any thread).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::size_t w = write_.load(std::memory_order_acquire);
    const std::size_t r = read_.load(std::memory_order_acquire);
    return w >= r ? w - r : slots_ - r + w;
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  /// size() / capacity(), for terraind_ring_fill_ratio.
  [[nodiscard]] double fill_ratio() const noexcept {
    return static_cast<double>(size()) / static_cast<double>(capacity());
  }

 private:
  const std::size_t slots_;
  T* storage_ = nullptr;
  // Producer-owned line: its index and its cached copy of the consumer's.
  alignas(kCacheLineBytes) std::atomic<std::size_t> write_{0};
  std::size_t read_cache_ = 0;
  // Consumer-owned line.
  alignas(kCacheLineBytes) std::atomic<std::size_t> read_{0};
  std::size_t write_cache_ = 0;
  // Keep whatever follows the ring off the consumer's line.
  char pad_[kCacheLineBytes - sizeof(std::atomic<std::size_t>) - sizeof(std::size_t)] = {};
};

}  // namespace terraind
