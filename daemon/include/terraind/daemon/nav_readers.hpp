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
#include <string_view>
#include <thread>

#include "terraind/config/config.hpp"
#include "terraind/hal/nmea.hpp"
#include "terraind/hal/packet_source.hpp"
#include "terraind/hal/velodyne_position.hpp"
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

/// A sink that pushes into a ring, counting what went in and what a full ring dropped.
class RingSink final : public NavSink {
 public:
  RingSink(NavRing& ring, NavSensorMetrics& m) : ring_(&ring), m_(&m) {}
  void put(const egomotion::NavMeasurement& meas) override {
    if (ring_->try_push(meas)) {
      m_->measurements.add();
    } else {
      m_->ring_full.add();  // the egomotion thread is behind: the newest is dropped
    }
  }

 private:
  NavRing* ring_;
  NavSensorMetrics* m_;
};

/// An RMC sentence with status A (valid) -> speed over ground (taken as the forward speed),
/// course over ground above gps.min_course_speed_mps and, with `with_fix`, its position as a
/// fix (sigma 2 x gps.uere_m: RMC has no HDOP). False for an RMC that is not valid.
bool rmc_measurements(const hal::nmea::Rmc& r, std::int64_t t_ns, const config::GpsConfig& c, bool with_fix,
                      NavSink& sink);

/// The lidar's position packets as GPS input (egomotion.lidar_gps): each new $GPRMC sentence
/// (the packets repeat the last one until the receiver sends the next) becomes measurements
/// stamped with the packet's arrival, the clock of the scans.
class LidarGpsDecoder {
 public:
  explicit LidarGpsDecoder(const config::GpsConfig& c) : c_(c) {}
  void feed(const hal::Datagram& d, NavSink& sink, NavSensorMetrics& m);

 private:
  config::GpsConfig c_;
  hal::PositionPacket packet_;
  std::array<char, hal::nmea::kMaxSentenceBytes + 1> last_{};
  std::size_t last_size_ = 0;
};

/// A serial device's byte stream -> measurements (what a NavReader runs).
class ByteDecoder {
 public:
  virtual ~ByteDecoder() = default;
  virtual void feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink,
                    NavSensorMetrics& m) = 0;
};

/// Xbus bytes -> rates of turn, attitude (EulerAngles or Quaternion, in whatever frame the
/// device reports: ENU, NED or NWU) and, with imu.gnss, an MTi-G's fixes. The device's sample
/// time (SampleTimeFine, 10 kHz) is mapped onto the host clock (ClockAnchor); rates and
/// attitude are turned from the IMU's axes into the vehicle's by imu.mount_rpy_deg.
class ImuDecoder final : public ByteDecoder {
 public:
  explicit ImuDecoder(const config::ImuConfig& c);
  void feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink,
            NavSensorMetrics& m) override;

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
class GpsDecoder final : public ByteDecoder {
 public:
  explicit GpsDecoder(const config::GpsConfig& c);
  void feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink,
            NavSensorMetrics& m) override;

 private:
  void sentence(std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m);
  config::GpsConfig c_;
  hal::nmea::LineAssembler lines_;
  hal::nmea::Sentence s_;
  egomotion::ClockAnchor clock_;
  std::uint64_t lines_lost_ = 0;  ///< overlong and cut lines already counted
};

/// One device's reader thread: its port, its decoder, its ring. Started at construction,
/// stopped and joined by stop() or the destructor.
class NavReader {
 public:
  /// `port` opened already (start-up tier); `ring`, `m` and `log` outlive the reader.
  NavReader(std::unique_ptr<hal::SerialPort> port, NavSensor which, const config::Config& c, NavRing& ring,
            NavSensorMetrics& m, RtLog& log);
  ~NavReader();
  NavReader(const NavReader&) = delete;
  NavReader& operator=(const NavReader&) = delete;
  void stop();
  /// How often a lost port is opened again.
  static constexpr int kReopenPeriodMs = 1000;

 private:
  void run();
  void reconnect(std::string_view name);
  std::unique_ptr<hal::SerialPort> port_;
  NavSensor which_;
  NavSensorMetrics& m_;
  RingSink sink_;
  RtLog& log_;
  std::unique_ptr<ByteDecoder> decoder_;
  std::atomic<bool> stop_{false};
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace terraind::daemon
