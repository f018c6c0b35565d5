// libFuzzer target for the egomotion EKF (pipeline/egomotion: ekf, navigator, geodetic), as the
// daemon feeds it: any input is a sequence of 26-byte records, each one measurement (kind, a
// time step, three values and two sigmas as raw doubles or floats: NaN, infinities, huge and
// tiny numbers included) or, for kind 5, a scan stamp asking for the motion. Whatever the
// filter takes or refuses, its state and covariance must stay finite, the covariance symmetric
// with a non-negative diagonal, and every motion it gives finite. Built by
// tests/fuzz/CMakeLists.txt under -DTERRAIND_FUZZ=ON.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "terraind/pipeline/egomotion/navigator.hpp"
#include "fuzz_util.hpp"

namespace ego = terraind::egomotion;

namespace {

using terraind::fuzz::check;

double value(const std::uint8_t* p, bool as_float) {
  if (as_float) {
    float f = 0.0F;
    std::memcpy(&f, p, sizeof f);
    return static_cast<double>(f);
  }
  double d = 0.0;
  std::memcpy(&d, p, sizeof d);
  return d;
}

void check_filter(const ego::Ekf& f) {
  check(f.state().allFinite());
  check(f.covariance().allFinite());
  for (int i = 0; i < ego::kStateSize; ++i) {
    check(f.covariance()(i, i) >= 0.0);
    for (int j = 0; j < i; ++j) check(f.covariance()(i, j) == f.covariance()(j, i));
  }
  check(std::isfinite(f.odometry().x_m) && std::isfinite(f.odometry().y_m) && std::isfinite(f.odometry().yaw_rad));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kRecord = 26;
  ego::Navigator nav(ego::NavigatorConfig{});
  std::int64_t t = 1'000'000'000;
  for (std::size_t at = 0; at + kRecord <= size; at += kRecord) {
    const std::uint8_t* r = data + at;
    const int kind = r[0] % 6;
    const bool as_float = (r[0] & 0x80) != 0;
    // The step: 0 to 65.5 ms, or with bit 6 of the kind byte a step back of up to 65.5 ms.
    const std::int64_t step = static_cast<std::int64_t>(r[1] | (r[2] << 8)) * 1'000;
    t += (r[0] & 0x40) != 0 ? -step : step;
    const std::uint8_t* v = r + 3;
    const double a = value(v, as_float), b = value(v + 8, as_float);
    const double c = as_float ? value(v + 4, true) : static_cast<double>(static_cast<std::int8_t>(v[16]));
    const double s1 = as_float ? value(v + 12, true) : std::ldexp(1.0, static_cast<std::int8_t>(v[17]) % 40);
    const double s2 = as_float ? value(v + 16, true) : std::ldexp(1.0, static_cast<std::int8_t>(v[18]) % 40) - 1.0;
    if (kind == 5) {
      ego::Pose2d m;
      if (nav.motion_to_scan(t, m)) {
        check(std::isfinite(m.x_m) && std::isfinite(m.y_m) && std::isfinite(m.yaw_rad));
      }
    } else {
      const ego::NavMeasurement meas{static_cast<ego::NavKind>(kind), t, {a, b, c}, s1, s2};
      (void)nav.feed(meas);
    }
    check_filter(nav.ekf());
  }
  return 0;
}
