// Clock readings in nanoseconds for the hal back-ends (arrival stamps, waits). Private to
// hal/src.
#pragma once

#include <time.h>

#include <algorithm>
#include <cstdint>

namespace terraind::hal {

inline constexpr std::int64_t kNsPerS = 1'000'000'000LL;

/// clock_gettime(id) as ns (CLOCK_MONOTONIC for waits and deadlines, CLOCK_REALTIME for
/// stamps that compare with capture files).
[[nodiscard]] inline std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

/// poll(2) takes milliseconds: round a positive wait up, so that a short one still waits.
[[nodiscard]] inline int poll_ms(std::int64_t timeout_ns) {
  if (timeout_ns <= 0) return 0;
  const std::int64_t ms = (timeout_ns + 999'999) / 1'000'000;
  return static_cast<int>(std::min<std::int64_t>(ms, 1'000'000'000));
}

}  // namespace terraind::hal
