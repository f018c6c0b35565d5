// Latest-value mailbox between one writer and one reader (a triple buffer).
//
// Edge semantics: OVERWRITES THE OLDEST. The writer never waits and never fails: a value the
// reader has not taken yet is replaced by the newer one (counted by the writer as `overwritten`).
// Used for perception -> telemetry grids, where only the latest grid matters to the status page
// and the grid publisher, and the perception thread must never block or allocate.
//
// Three preallocated T live here for good: the writer fills back(), publish() swaps it with the
// middle one, and the reader's take() swaps the middle one with its front() when a fresh value is
// there. The swaps are one atomic exchange each; no element is copied or allocated.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace terraind {

template <typename T>
class TripleBuffer {
 public:
  /// Each of the three slots is a copy of `prototype` (allocate the storage there, once).
  explicit TripleBuffer(const T& prototype) : slots_{prototype, prototype, prototype} {}

  /// Writer: the slot to fill.
  [[nodiscard]] T& back() noexcept { return slots_[back_]; }
  /// Writer: hands back() to the reader; returns true when an unread value was overwritten.
  bool publish() noexcept {
    const std::uint8_t prev =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
    return (prev & kFresh) != 0;
  }

  /// Reader: takes the newest published value into front(); false when nothing new came.
  bool take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    return true;
  }
  /// Reader: the value taken last (a copy of the prototype before the first take()).
  [[nodiscard]] const T& front() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndex = 0x3;
  std::array<T, 3> slots_;
  std::uint8_t back_ = 0;                // writer-owned
  std::atomic<std::uint8_t> middle_{1};  // shared: index | kFresh
  std::uint8_t front_ = 2;               // reader-owned
};

}  // namespace terraind
