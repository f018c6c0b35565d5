// Logging from real-time threads: a record is formatted into a preallocated slot of an SPSC
// ring (one ring per logging thread) and written out later by the telemetry thread. The
// real-time side never blocks, allocates or writes to a file: when the ring is full the record
// is dropped and counted (edge semantics: DROPS THE NEWEST).
#pragma once

#include <array>
#include <cstdarg>
#include <cstdint>
#include <cstdio>

#include "terraind/pipeline/spsc_ring.hpp"
#include "terraind/pipeline/stage_metrics.hpp"

namespace terraind {

enum class LogLevel : std::uint8_t { Trace = 0, Debug, Info, Warn, Error, Off };

struct LogRecord {
  std::int64_t stamp_ns = 0;  ///< monotonic
  LogLevel level = LogLevel::Info;
  std::array<char, 232> text;  ///< NUL-terminated, truncated to fit; left uninitialised
  LogRecord() noexcept {}      // NOLINT: no zero fill of text on every claim
};

class RtLog {
 public:
  RtLog(std::size_t slots, LogLevel min_level) : ring_(slots), min_level_(min_level) {}

  /// printf-style; any thread may call it as long as only ONE thread uses this RtLog.
  __attribute__((format(printf, 3, 4))) void log(LogLevel level, const char* fmt, ...) noexcept {
    if (level < min_level_) return;
    LogRecord* r = ring_.try_claim();
    if (r == nullptr) {
      dropped_.add();
      return;
    }
    r->stamp_ns = monotonic_ns();
    r->level = level;
    va_list ap;
    va_start(ap, fmt);
    (void)std::vsnprintf(r->text.data(), r->text.size(), fmt, ap);
    va_end(ap);
    ring_.publish();
  }

  /// Telemetry side: the oldest record or nullptr; pop() after use.
  [[nodiscard]] LogRecord* front() noexcept { return ring_.front(); }
  void pop() noexcept { ring_.pop(); }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.get(); }
  [[nodiscard]] double fill_ratio() const noexcept { return ring_.fill_ratio(); }

 private:
  SpscRing<LogRecord> ring_;
  LogLevel min_level_;
  Counter dropped_;
};

}  // namespace terraind
