// Recognising the sensor from what its packets and calibration say (issue 2: block ids,
// packet rate, factory bytes, laser count). The VLP-16's early firmware sends the HDL-32E's
// product byte, so that byte alone never decides between the two.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "terraind/hal/velodyne/sensor.hpp"

namespace terraind::hal::velodyne {

struct DetectResult {
  SensorModel model = SensorModel::Unknown;  ///< Unknown: ambiguous or no evidence
  std::string reason;                        ///< what decided, or what disagreed
};

/// Accumulates evidence over the first data packets of a stream.
class SensorDetector {
 public:
  /// `arrival_ns` is the host/capture time (fallback when packets carry no GPS time).
  void add_packet(const std::uint8_t* data, std::size_t size, std::int64_t arrival_ns);
  /// Laser count of the calibration the operator gave (0: none).
  void set_calibration_lasers(std::size_t n) { calibration_lasers_ = n; }
  [[nodiscard]] DetectResult result() const;
  [[nodiscard]] std::size_t packets() const { return packets_; }

 private:
  std::size_t packets_ = 0;
  std::size_t lower_block_packets_ = 0;
  std::size_t product_21_ = 0, product_22_ = 0, other_product_ = 0;
  std::size_t dual_packets_ = 0;
  std::size_t calibration_lasers_ = 0;
  // Packet period from the GPS clock (robust to capture jitter) and from arrival times.
  std::uint32_t last_gps_us_ = 0;
  double gps_sum_us_ = 0.0;
  std::size_t gps_intervals_ = 0;
  std::int64_t last_arrival_ns_ = 0;
  double arrival_sum_ns_ = 0.0;
  std::size_t arrival_intervals_ = 0;
};

}  // namespace terraind::hal::velodyne
