// Clock readings in nanoseconds for the hal back-ends (arrival stamps, waits). Private to
// hal/src.
#pragma once

#include <time.h>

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

}  // namespace terraind::hal
