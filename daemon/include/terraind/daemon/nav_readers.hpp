// The egomotion EKF's serial inputs (DESIGN.md step 2; docs/egomotion.md "In the daemon"): an
// Xsens MTi (Xbus, MTData2) and an NMEA 0183 GPS receiver, each read by a thread of its own
// (terraind-imu, terraind-gps) into an SPSC ring that the egomotion thread drains at each scan.
// A port of its own per device keeps a slow or silent device from delaying the lidar's rx
// thread, and each ring keeps its single producer.
//
// The decoders are pure (bytes and arrival times in, measurements out) so tests feed them the
// real recorded bytes; the readers add the port, the ring and the counting.
#pragma once

#include <Eigen/Core>

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <thread>

#include "terraind/config/config.hpp"
#include "terraind/hal/nmea.hpp"
#include "terraind/hal/serial_port.hpp"
#include "terraind/hal/xbus.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "terraind/pipeline/rt_log.hpp"
#include "terraind/pipeline/spsc_ring.hpp"
#include "terraind/pipeline/stage_metrics.hpp"

namespace terraind::daemon {

using NavRing = SpscRing<egomotion::NavMeasurement>;

/// Where decoded measurements go (the reader's ring; a vector in tests).
class NavSink {
 public:
  virtual ~NavSink() = default;
  virtual void put(const egomotion::NavMeasurement& m) = 0;
};

/// Xbus bytes -> rates of turn, attitude (EulerAngles or Quaternion, in whatever frame the
/// device reports: ENU, NED or NWU) and, with imu.gnss, an MTi-G's fixes. The device's sample
/// time (SampleTimeFine, 10 kHz) is mapped onto the host clock (ClockAnchor); rates and
/// attitude are turned from the IMU's axes into the vehicle's by imu.mount_rpy_deg.
class ImuDecoder {
 public:
  explicit ImuDecoder(const config::ImuConfig& c);
  void feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m);

 private:
  void message(std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m);
  config::ImuConfig c_;
  Eigen::Matrix3d vehicle_from_imu_;
  hal::xbus::Framer framer_;
  hal::xbus::MtData2 data_;
  egomotion::ClockAnchor clock_;
  std::uint64_t framer_bad_ = 0;  ///< framer losses already counted
};

/// NMEA bytes -> GGA fixes (sigma uere * HDOP), RMC speed over ground and, above
/// gps.min_course_speed_mps, course over ground. The sentence's UTC time of day is mapped onto
/// the host clock (ClockAnchor, one day's period). GGA without a fix (quality 0), entered by
/// hand (7) or simulated (8), and RMC with status V are counted as unused.
class GpsDecoder {
 public:
  explicit GpsDecoder(const config::GpsConfig& c);
  void feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m);

 private:
  void sentence(std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m);
  config::GpsConfig c_;
  hal::nmea::LineAssembler lines_;
  hal::nmea::Sentence s_;
  egomotion::ClockAnchor clock_;
  std::uint64_t overlong_ = 0, cut_ = 0;
};

/// One device's reader thread: its port, its decoder, its ring. Started at construction,
/// stopped and joined by stop() or the destructor.
class NavReader : private NavSink {
 public:
  /// `port` opened already (start-up tier); `ring`, `m` and `log` outlive the reader.
  NavReader(std::unique_ptr<hal::SerialPort> port, NavSensor which, const config::Config& c, NavRing& ring,
            NavSensorMetrics& m, RtLog& log);
  ~NavReader() override;
  NavReader(const NavReader&) = delete;
  NavReader& operator=(const NavReader&) = delete;
  void stop();

 private:
  void run();
  void put(const egomotion::NavMeasurement& meas) override;
  std::unique_ptr<hal::SerialPort> port_;
  NavSensor which_;
  NavRing& ring_;
  NavSensorMetrics& m_;
  RtLog& log_;
  std::unique_ptr<ImuDecoder> imu_;
  std::unique_ptr<GpsDecoder> gps_;
  std::atomic<bool> stop_{false};
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace terraind::daemon
