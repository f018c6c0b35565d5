// The rotation that levels the sensor's points with its mounting roll and pitch (the grid and
// the virtual scan keep the sensor's own x and y: no yaw).
#pragma once

#include <array>
#include <cmath>
#include <numbers>

namespace terraind {

/// Rows of R = Ry(pitch) * Rx(roll): sensor axes to the levelled frame, v' = R v.
inline std::array<float, 9> levelling_rotation(double roll_deg, double pitch_deg) {
  const double r = roll_deg * std::numbers::pi / 180.0;
  const double p = pitch_deg * std::numbers::pi / 180.0;
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p);
  const double m[9] = {cp, sp * sr, sp * cr, 0.0, cr, -sr, -sp, cp * sr, cp * cr};
  std::array<float, 9> out{};
  for (std::size_t i = 0; i < 9; ++i) out[i] = static_cast<float>(m[i]);
  return out;
}

}  // namespace terraind
