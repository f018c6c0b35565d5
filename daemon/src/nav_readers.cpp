// The EKF's serial inputs: Xsens IMU and NMEA GPS decoders and their reader threads.
#include "terraind/daemon/nav_readers.hpp"

#include <pthread.h>

#include <Eigen/Geometry>

#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string_view>

#include "terraind/pipeline/egomotion/geodetic.hpp"

namespace terraind::daemon {
namespace {

namespace xbus = hal::xbus;
namespace nmea = hal::nmea;
using egomotion::NavKind;
using egomotion::NavMeasurement;

constexpr double kDeg = std::numbers::pi / 180.0;
/// SampleTimeFine counts 10 kHz ticks in 32 bits: 100 us a tick, wrapping after 4.97 days.
constexpr std::int64_t kTickNs = 100'000;
constexpr std::int64_t kTickPeriodNs = (std::int64_t{1} << 32) * kTickNs;
constexpr std::int64_t kDayNs = 86'400LL * 1'000'000'000LL;

/// The local frame an Xsens output is given in, as a rotation into NWU. The orientation is taken
/// as that of the unit's own axes (as mounted, imu.mount_rpy_deg) in that frame; the real
/// captures are ENU, so only that case is checked on real data.
bool nwu_from(xbus::Frame f, Eigen::Matrix3d& out) {
  switch (f) {
    case xbus::Frame::EastNorthUp: out << 0, 1, 0, -1, 0, 0, 0, 0, 1; return true;
    case xbus::Frame::NorthEastDown: out = Eigen::Vector3d(1, -1, -1).asDiagonal(); return true;
    case xbus::Frame::NorthWestUp: out.setIdentity(); return true;
    case xbus::Frame::Invalid: break;
  }
  return false;
}

/// The host time of a device time (ClockAnchor), counting the anchor's restarts.
std::int64_t anchored(egomotion::ClockAnchor& clock, std::int64_t device_ns, std::int64_t arrival_ns,
                      NavSensorMetrics& m) {
  const std::uint64_t restarts = clock.restarts();
  const std::int64_t t = clock.host_time(device_ns, arrival_ns);
  if (clock.restarts() != restarts) m.clock_restarts.add();
  return t;
}

}  // namespace

ImuDecoder::ImuDecoder(const config::ImuConfig& c) : c_(c), clock_(kTickPeriodNs) {
  const Eigen::Vector3d rpy(c.mount_rpy_deg[0] * kDeg, c.mount_rpy_deg[1] * kDeg, c.mount_rpy_deg[2] * kDeg);
  vehicle_from_imu_ = egomotion::rotation_from_euler(rpy);
}

void ImuDecoder::feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink,
                      NavSensorMetrics& m) {
  m.bytes.add(bytes.size());
  std::size_t done = 0;
  while (done < bytes.size()) {
    done += framer_.write(bytes.data() + done, bytes.size() - done);
    xbus::Message msg;
    while (framer_.next(msg)) {
      if (msg.mid != static_cast<std::uint8_t>(xbus::Mid::MtData2)) {
        m.unused.add();  // wake-up, configuration answers, errors: not measurements
        continue;
      }
      if (xbus::parse_mtdata2(msg.payload, data_).status != xbus::Status::Ok) {
        m.bad.add();
        continue;
      }
      m.messages.add();
      message(arrival_ns, sink, m);
    }
  }
  const xbus::FramerCounters& fc = framer_.counters();
  const std::uint64_t bad = fc.bad_checksum + fc.oversize;
  m.bad.add(bad - framer_bad_);
  framer_bad_ = bad;
}

void ImuDecoder::message(std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m) {
  const xbus::MtData2& d = data_;
  const std::int64_t t =
      d.has_sample_time_fine
          ? anchored(clock_, static_cast<std::int64_t>(d.sample_time_fine) * kTickNs, arrival_ns, m)
          : arrival_ns;
  bool used = false;
  if (d.rate_of_turn.present) {
    const Eigen::Vector3d w = vehicle_from_imu_ * Eigen::Vector3d(d.rate_of_turn.v[0], d.rate_of_turn.v[1], d.rate_of_turn.v[2]);
    sink.put({NavKind::Rates, t, {w.x(), w.y(), w.z()}, 0.0, 0.0});
    used = true;
  }
  // The IMU's orientation in its local frame (Euler angles preferred, else the quaternion).
  Eigen::Matrix3d local_from_imu;
  Eigen::Matrix3d nwu_from_local;
  bool have = false;
  if (d.euler_angles.present && nwu_from(xbus::frame_of(d.euler_angles.xdi), nwu_from_local)) {
    const auto& e = d.euler_angles.v;
    local_from_imu = egomotion::rotation_from_euler({e[0] * kDeg, e[1] * kDeg, e[2] * kDeg});
    have = true;
  } else if (d.quaternion.present && nwu_from(xbus::frame_of(d.quaternion.xdi), nwu_from_local)) {
    const auto& q = d.quaternion.v;
    const Eigen::Quaterniond qq(q[0], q[1], q[2], q[3]);
    if (qq.norm() > 0.5) {
      local_from_imu = qq.normalized().toRotationMatrix();
      have = true;
    }
  }
  if (have) {
    const Eigen::Vector3d rpy =
        egomotion::euler_from_rotation(nwu_from_local * local_from_imu * vehicle_from_imu_.transpose());
    sink.put({NavKind::Attitude, t, {rpy.x(), rpy.y(), rpy.z()}, c_.sigma_tilt_deg * kDeg,
              c_.sigma_yaw_deg > 0.0 ? c_.sigma_yaw_deg * kDeg : 0.0});
    used = true;
  }
  if (c_.gnss && d.lat_lon.present) {
    const bool h = d.altitude_ellipsoid.present;
    sink.put({NavKind::Fix, t, {d.lat_lon.v[0], d.lat_lon.v[1], h ? d.altitude_ellipsoid.v[0] : NAN},
              c_.sigma_gnss_m, h ? 2.0 * c_.sigma_gnss_m : 0.0});
    used = true;
  }
  if (!used) m.unused.add();
}

bool rmc_measurements(const nmea::Rmc& r, std::int64_t t, const config::GpsConfig& c, bool with_fix, NavSink& sink) {
  if (!r.valid) return false;  // status V: the receiver has no fix
  if (r.has_speed) {
    // Speed over ground is a magnitude and the course the direction of travel: the navigator
    // tells forwards from backwards by the course against its heading, so the course goes
    // first and the speed of the same stamp takes its direction (egomotion::Navigator).
    if (r.has_course && r.speed_mps >= c.min_course_speed_mps) {
      sink.put({NavKind::Course, t, {egomotion::nwu_yaw_from_course_deg(r.course_deg), 0.0, 0.0},
                c.sigma_course_deg * kDeg, 0.0});
    }
    sink.put({NavKind::Speed, t, {r.speed_mps, 0.0, 0.0}, c.sigma_speed_mps, 0.0});
  }
  if (with_fix && r.has_position) {
    sink.put({NavKind::Fix, t, {r.lat_deg, r.lon_deg, NAN}, 2.0 * c.uere_m, 0.0});
  }
  return true;
}

void LidarGpsDecoder::feed(const hal::Datagram& d, NavSink& sink, NavSensorMetrics& m) {
  m.bytes.add(d.size);
  if (hal::parse_position_packet(d.bytes.data(), d.size, packet_) != hal::PositionStatus::Ok) {
    m.bad.add();
    return;
  }
  if (!packet_.has_nmea) {
    m.unused.add();  // no receiver attached
    return;
  }
  if (std::string_view(packet_.nmea_text.data(), packet_.nmea_size) == std::string_view(last_.data(), last_size_)) {
    m.unused.add();  // the sentence of the packets before: already taken
    return;
  }
  last_ = packet_.nmea_text;
  last_size_ = packet_.nmea_size;
  if (packet_.nmea_status != nmea::Status::Ok) {
    m.bad.add();
    return;
  }
  m.messages.add();
  if (packet_.nmea.kind != nmea::Formatter::Rmc || !rmc_measurements(packet_.nmea.rmc, d.arrival_ns, c_, true, sink)) {
    m.unused.add();
  }
}

GpsDecoder::GpsDecoder(const config::GpsConfig& c) : c_(c), clock_(kDayNs) {}

void GpsDecoder::feed(std::span<const std::uint8_t> bytes, std::int64_t arrival_ns, NavSink& sink,
                      NavSensorMetrics& m) {
  m.bytes.add(bytes.size());
  for (const std::uint8_t b : bytes) {
    if (!lines_.push(b)) continue;
    switch (nmea::parse_sentence(lines_.data(), lines_.size(), s_)) {
      case nmea::Status::Ok:
        m.messages.add();
        sentence(arrival_ns, sink, m);
        break;
      case nmea::Status::Unsupported: m.unused.add(); break;  // GSV, GSA, VTG, ...
      case nmea::Status::BadChecksum:
      case nmea::Status::NoChecksum:
      case nmea::Status::Malformed: m.bad.add(); break;
    }
  }
  const std::uint64_t lost = lines_.overlong() + lines_.cut_lines();
  m.bad.add(lost - lines_lost_);
  lines_lost_ = lost;
}

void GpsDecoder::sentence(std::int64_t arrival_ns, NavSink& sink, NavSensorMetrics& m) {
  const auto stamp = [&](const nmea::UtcTime& u) {
    return u.present ? anchored(clock_, u.ns_of_day(), arrival_ns, m) : arrival_ns;
  };
  if (s_.kind == nmea::Formatter::Gga) {
    const nmea::Gga& g = s_.gga;
    // Quality 0: no fix; 7: entered by hand; 8: the receiver's simulator. None is a measurement.
    if (!g.has_position || g.quality == 0 || g.quality == 7 || g.quality == 8) {
      m.unused.add();
      return;
    }
    const double sigma = c_.uere_m * (g.has_hdop && g.hdop > 0.0 ? g.hdop : 2.0);
    const bool h = g.has_altitude;
    const double height = h ? g.altitude_msl_m + (g.has_geoid_separation ? g.geoid_separation_m : 0.0) : NAN;
    sink.put({NavKind::Fix, stamp(g.time), {g.lat_deg, g.lon_deg, height}, sigma, h ? 2.0 * sigma : 0.0});
    return;
  }
  if (s_.kind == nmea::Formatter::Rmc) {
    const nmea::Rmc& r = s_.rmc;
    // GGA gives the fixes (with HDOP); RMC adds speed and course.
    if (!r.has_speed || !rmc_measurements(r, stamp(r.time), c_, false, sink)) m.unused.add();
    return;
  }
  m.unused.add();
}

NavReader::NavReader(std::unique_ptr<hal::SerialPort> port, NavSensor which, const config::Config& c,
                     NavRing& ring, NavSensorMetrics& m, RtLog& log)
    : port_(std::move(port)), which_(which), m_(m), sink_(ring, m), log_(log) {
  if (which == NavSensor::Imu) {
    decoder_ = std::make_unique<ImuDecoder>(c.egomotion.imu);
  } else {
    decoder_ = std::make_unique<GpsDecoder>(c.egomotion.gps);
  }
  thread_ = std::thread([this] { run(); });
}

NavReader::~NavReader() { stop(); }

void NavReader::stop() {
  stop_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
}

void NavReader::run() {
  ::pthread_setname_np(::pthread_self(), which_ == NavSensor::Imu ? "terraind-imu" : "terraind-gps");
  constexpr std::int64_t kPollNs = 50'000'000;  // sees stop() within 50 ms
  const std::string_view name = nav_sensor_name(which_);
  const int n = static_cast<int>(name.size());
  std::array<std::uint8_t, 512> buf{};
  while (!stop_.load(std::memory_order_relaxed)) {
    const hal::SerialRead r = port_->read(buf, kPollNs);
    if (r.status == hal::ReadStatus::Ok) {
      decoder_->feed(std::span<const std::uint8_t>(buf.data(), r.bytes), r.arrival_ns, sink_, m_);
    } else if (r.status == hal::ReadStatus::End) {
      log_.log(LogLevel::Warn, "%.*s: end of input", n, name.data());
      return;
    } else if (r.status == hal::ReadStatus::Error) {
      m_.read_errors.add();
      reconnect(name);
    }
  }
}

void NavReader::reconnect(std::string_view name) {
  // The device went away (a USB adapter unplugged, a hung-up line) or its reads fail: close it
  // and open it again by its path once a second until it is back. The framers resynchronise
  // on the next message start; a message cut by the loss is counted as bad.
  const int n = static_cast<int>(name.size());
  log_.log(LogLevel::Error, "%.*s port lost: %s; opening it again every %d ms", n, name.data(),
           port_->error().c_str(), kReopenPeriodMs);
  m_.port_lost.set(1);
  for (std::uint64_t attempt = 1; !stop_.load(std::memory_order_relaxed); ++attempt) {
    for (int waited = 0; waited < kReopenPeriodMs && !stop_.load(std::memory_order_relaxed); waited += 50) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (stop_.load(std::memory_order_relaxed)) return;
    if (port_->reopen()) {
      m_.reconnects.add();
      m_.port_lost.set(0);
      log_.log(LogLevel::Warn, "%.*s port open again after %llu attempts", n, name.data(),
               static_cast<unsigned long long>(attempt));
      return;
    }
    // Said on the first failed attempt and about every minute after it.
    if (attempt % 60 == 1) {
      log_.log(LogLevel::Warn, "%.*s port still lost: %s", n, name.data(), port_->error().c_str());
    }
  }
}

}  // namespace terraind::daemon
