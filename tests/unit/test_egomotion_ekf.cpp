// The egomotion EKF (thesis 4.5, eq. 4.6-4.7; pipeline/egomotion/ekf.hpp): its motion model
// against closed-form drives, its updates against simulated sensors with known noise, and the
// real Xsens MTi and DGPS logs of ../shared/data through the project's own parsers.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "terraind/hal/nmea.hpp"
#include "terraind/hal/xbus.hpp"
#include "terraind/pipeline/egomotion/ekf.hpp"
#include "terraind/pipeline/egomotion/geodetic.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"

namespace ego = terraind::egomotion;
namespace nmea = terraind::hal::nmea;
namespace xbus = terraind::hal::xbus;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr std::int64_t kSecond = 1'000'000'000;

double wrap(double a) { return std::remainder(a, 2.0 * kPi); }

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::int64_t at(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

}  // namespace

TEST(EgomotionEkf, PredictsAStraightDriveAlongItsHeadingAndPitch) {
  ego::Ekf f;
  ASSERT_EQ(f.position(0, {0.0, 0.0, 0.0}, 0.1, 0.1), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.attitude(0, 0.0, 0.1, 0.5, 0.01, 0.01), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.speed(0, 10.0, 0.1), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.predict_to(2 * kSecond), ego::EkfStatus::Accepted);
  // REP-103: a positive pitch lowers the nose, so the drive goes down.
  const double d = 20.0;
  EXPECT_NEAR(f.state()[ego::kX], d * std::cos(0.1) * std::cos(0.5), 1e-9);
  EXPECT_NEAR(f.state()[ego::kY], d * std::cos(0.1) * std::sin(0.5), 1e-9);
  EXPECT_NEAR(f.state()[ego::kZ], -d * std::sin(0.1), 1e-9);
  EXPECT_NEAR(f.state()[ego::kV], 10.0, 1e-12);
  // Uncertainty grows along the drive: the heading's part across it.
  EXPECT_GT(f.covariance()(ego::kY, ego::kY), 0.1 * 0.1);
}

TEST(EgomotionEkf, FollowsACircleFromRatesOfTurnAndSpeed) {
  // 5 m/s with 0.2 rad/s for 10 s: a circle of 25 m radius, rates at 100 Hz.
  const double v = 5.0, w = 0.2, radius = v / w;
  ego::Ekf f;
  ASSERT_EQ(f.position(0, {0.0, 0.0, 0.0}, 0.01, 0.01), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.attitude(0, 0.0, 0.0, 0.0, 0.001, 0.001), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.speed(0, v, 0.01), ego::EkfStatus::Accepted);
  for (int k = 0; k <= 1000; ++k) {
    ASSERT_EQ(f.rates(at(k * 0.01), {0.0, 0.0, w}), ego::EkfStatus::Accepted);
  }
  const double t = 10.0;
  // The midpoint angles make the error second order: under 1 mm here, where eq. 4.7's
  // angles of the step's start would leave v w dt t / 2 = 5 cm.
  EXPECT_NEAR(f.state()[ego::kX], radius * std::sin(w * t), 1e-3);
  EXPECT_NEAR(f.state()[ego::kY], radius * (1.0 - std::cos(w * t)), 1e-3);
  EXPECT_NEAR(f.state()[ego::kYaw], wrap(w * t), 1e-9);
  EXPECT_EQ(f.counts(ego::EkfInput::Rates).accepted, 1001U);
}

TEST(EgomotionEkf, TurnsAboutTheLevelAxesWhateverTheRoll) {
  // A level turn at 0.3 rad/s, the vehicle rolled 30 deg (on a side slope): the gyro sees the
  // turn on its y and z axes. The yaw must turn by the whole rate, roll and pitch stay.
  const double roll = 30.0 * kDeg, r = 0.3;
  const Eigen::Vector3d omega(0.0, std::sin(roll) * r, std::cos(roll) * r);
  const Eigen::Vector3d e = ego::euler_rates(roll, 0.0, omega);
  EXPECT_NEAR(e.x(), 0.0, 1e-12);
  EXPECT_NEAR(e.y(), 0.0, 1e-12);
  EXPECT_NEAR(e.z(), r, 1e-12);
  ego::Ekf f;
  ASSERT_EQ(f.attitude(0, roll, 0.0, 0.0, 0.001, 0.001), ego::EkfStatus::Accepted);
  for (int k = 0; k <= 100; ++k) ASSERT_EQ(f.rates(at(k * 0.01), omega), ego::EkfStatus::Accepted);
  EXPECT_NEAR(f.state()[ego::kYaw], r, 1e-9);
  EXPECT_NEAR(f.state()[ego::kRoll], roll, 1e-9);
  EXPECT_NEAR(f.state()[ego::kPitch], 0.0, 1e-9);
}

TEST(EgomotionEkf, SmoothsNoisyGpsOnACurvedDriveAndStaysConsistent) {
  // Simulated sensors with the noise the filter is told: gyro at 100 Hz (white, 0.05 rad/s a
  // sample: 0.005 rad/sqrt(s)), ground speed at 10 Hz (0.1 m/s), tilt at 10 Hz (no heading
  // reference), GPS at 1 Hz (2 m) with its course over ground (3 deg). Two minutes of a drive
  // at 8 m/s weaving with +-0.15 rad/s.
  ego::EkfConfig c;
  c.gyro_noise_rad_s = 0.005;
  c.accel_noise_mps2 = 0.5;
  ego::Ekf f(c);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double dt = 0.01, gyro_sd = 0.05, v0 = 8.0;
  double x = 0.0, y = 0.0, yaw = 0.3;
  int fixes = 0, inside = 0;
  double sq_err = 0.0, sq_fix = 0.0, sq_yaw = 0.0;
  for (int k = 0; k <= 12000; ++k) {
    const double t = k * dt;
    const double w = 0.15 * std::sin(2.0 * kPi * t / 20.0);
    const double v = v0 + std::sin(2.0 * kPi * t / 30.0);
    if (k > 0) {  // the truth: exact arcs of each step
      const double ym = yaw + 0.5 * w * dt;
      x += v * dt * std::cos(ym);
      y += v * dt * std::sin(ym);
      yaw = wrap(yaw + w * dt);
    }
    ASSERT_NE(f.rates(at(t), {0.0, 0.0, w + gyro_sd * n01(rng)}), ego::EkfStatus::Invalid);
    if (k % 10 == 0) {
      f.speed(at(t), v + 0.1 * n01(rng), 0.1);
      f.attitude(at(t), 0.01 * n01(rng), 0.01 * n01(rng), 0.0, 0.01, 0.0);
    }
    if (k % 100 == 0) {
      const double fx = x + 2.0 * n01(rng), fy = y + 2.0 * n01(rng);
      if (k > 0) {
        f.course(at(t), wrap(yaw + 3.0 * kDeg * n01(rng)), 3.0 * kDeg);
      }
      ASSERT_EQ(f.position(at(t), {fx, fy, 0.0}, 2.0, 0.0), ego::EkfStatus::Accepted) << "t " << t;
      if (t >= 20.0) {  // after the start-up
        const Eigen::Vector2d e(f.state()[ego::kX] - x, f.state()[ego::kY] - y);
        const Eigen::Matrix2d p = f.covariance().block<2, 2>(ego::kX, ego::kX);
        ++fixes;
        if (e.dot(p.ldlt().solve(e)) <= 13.816) ++inside;  // its own 99.9 % ellipse
        sq_err += e.squaredNorm();
        sq_fix += (fx - x) * (fx - x) + (fy - y) * (fy - y);
        sq_yaw += wrap(f.state()[ego::kYaw] - yaw) * wrap(f.state()[ego::kYaw] - yaw);
      }
    }
  }
  ASSERT_EQ(fixes, 101);
  const double rms = std::sqrt(sq_err / fixes), rms_fix = std::sqrt(sq_fix / fixes);
  // Measured: 0.64 m against the fixes' 2.89 m; 101 of 101 inside.
  EXPECT_LT(rms, 0.5 * rms_fix) << "filter " << rms << " m, raw fixes " << rms_fix << " m";
  EXPECT_LT(std::sqrt(sq_yaw / fixes), 1.5 * kDeg);
  EXPECT_GE(inside, 97) << "of " << fixes << " errors inside the filter's own 99.9 % ellipse";
  EXPECT_EQ(f.counts(ego::EkfInput::Position).gated, 0U);
  EXPECT_EQ(f.counts(ego::EkfInput::Speed).gated, 0U);
  // After 12,000 predictions and 1,500 updates the covariance is exactly symmetric.
  const ego::EkfCovariance p = f.covariance();
  EXPECT_TRUE(p == p.transpose());
  EXPECT_GT(p.diagonal().minCoeff(), 0.0);
}

TEST(EgomotionEkf, RefusesAnOutlierFixAndReinitialisesAfterAJump) {
  ego::Ekf f;
  ASSERT_EQ(f.attitude(0, 0.0, 0.0, 0.0, 0.01, 0.01), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.speed(0, 0.0, 0.05), ego::EkfStatus::Accepted);
  for (int k = 0; k < 10; ++k) ASSERT_EQ(f.position(at(k), {0.0, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Accepted);
  EXPECT_EQ(f.position(at(10), {50.0, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Gated);
  EXPECT_LT(std::abs(f.state()[ego::kX]), 0.5);
  EXPECT_EQ(f.position(at(11), {0.2, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Accepted);
  // The receiver comes back 30 m away and stays there: believed after 5 in a row.
  for (int k = 0; k < 4; ++k) {
    ASSERT_EQ(f.speed(at(12 + k), 0.0, 0.05), ego::EkfStatus::Accepted);  // odometry: standing
    EXPECT_EQ(f.position(at(12 + k), {30.0, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Gated) << k;
  }
  ASSERT_EQ(f.speed(at(16), 0.0, 0.05), ego::EkfStatus::Accepted);
  EXPECT_EQ(f.position(at(16), {30.0, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Reinitialised);
  EXPECT_DOUBLE_EQ(f.state()[ego::kX], 30.0);
  EXPECT_DOUBLE_EQ(f.covariance()(ego::kX, ego::kX), 1.0);
  EXPECT_EQ(f.position(at(17), {30.1, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Accepted);
  const ego::EkfInputCounts& n = f.counts(ego::EkfInput::Position);
  EXPECT_EQ(n.gated, 5U);
  EXPECT_EQ(n.reinitialised, 1U);
  EXPECT_EQ(n.accepted, 12U);
}

TEST(EgomotionEkf, RefusesStaleAndInvalidInputsAndCountsThem) {
  ego::Ekf f;
  ASSERT_EQ(f.rates(at(1.0), {0.0, 0.0, 0.1}), ego::EkfStatus::Accepted);
  EXPECT_EQ(f.rates(at(0.5), {0.0, 0.0, 0.1}), ego::EkfStatus::Stale);  // the filter does not go back
  EXPECT_EQ(f.rates(at(1.1), {0.0, NAN, 0.1}), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.speed(at(1.1), 3.0, 0.0), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.speed(at(1.1), INFINITY, 0.1), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.attitude(at(1.1), 0.0, 1.4, 0.0, 0.01, 0.01), ego::EkfStatus::Invalid);  // beyond max pitch
  EXPECT_EQ(f.position(at(1.1), {NAN, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.position(at(1.1), {0.0, 0.0, NAN}, 1.0, 0.0), ego::EkfStatus::Accepted);  // height unused
  EXPECT_EQ(f.position(at(0.9), {0.0, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Stale);
  // Values no ground vehicle reports (a corrupted input that passed its checksum).
  EXPECT_EQ(f.rates(at(1.1), {0.0, 0.0, 40.0}), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.speed(at(1.1), 200.0, 0.1), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.speed(at(1.1), 3.0, 1e7), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.position(at(1.1), {2e7, 0.0, 0.0}, 1.0, 0.0), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.course(at(1.1), 1e30, 0.1), ego::EkfStatus::Invalid);
  EXPECT_EQ(f.time_ns(), at(1.1));
  EXPECT_EQ(f.counts(ego::EkfInput::Rates).stale, 1U);
  EXPECT_EQ(f.counts(ego::EkfInput::Rates).invalid, 2U);
  EXPECT_EQ(f.counts(ego::EkfInput::Speed).invalid, 4U);
  EXPECT_EQ(f.counts(ego::EkfInput::Attitude).invalid, 1U);
  EXPECT_EQ(f.counts(ego::EkfInput::Position).invalid, 2U);
  EXPECT_EQ(f.counts(ego::EkfInput::Course).invalid, 1U);
  EXPECT_EQ(f.counts(ego::EkfInput::Position).stale, 1U);
  EXPECT_EQ(f.counts(ego::EkfInput::Position).accepted, 1U);
  // The last rates (0.1 rad/s at 1.0 s) hold for rate_timeout_s (0.2 s), no further: from 1.1 s
  // they turn the yaw 0.01 rad more, then it is held and its uncertainty grows at the
  // unmeasured turn rate.
  const double yaw = f.state()[ego::kYaw];
  ASSERT_EQ(f.predict_to(at(1.2)), ego::EkfStatus::Accepted);
  EXPECT_NEAR(f.state()[ego::kYaw] - yaw, 0.01, 1e-9);
  const double before = f.covariance()(ego::kYaw, ego::kYaw);
  ASSERT_EQ(f.predict_to(at(3.2)), ego::EkfStatus::Accepted);
  EXPECT_NEAR(f.state()[ego::kYaw] - yaw, 0.01, 1e-9);
  EXPECT_NEAR(f.covariance()(ego::kYaw, ego::kYaw) - before, 0.5 * 0.5 * 2.0, 1e-9);
  // Silent for longer than max_gap_s (10 s): the next input starts the filter again.
  ASSERT_TRUE(f.position_known());
  EXPECT_EQ(f.speed(at(14.0), 2.0, 0.1), ego::EkfStatus::Accepted);
  EXPECT_EQ(f.restarts(), 1U);
  EXPECT_FALSE(f.position_known());
  EXPECT_DOUBLE_EQ(f.state()[ego::kV], 2.0);
  EXPECT_EQ(f.time_ns(), at(14.0));
}

TEST(EgomotionEkf, AnglesWrapTheShortWayRound) {
  ego::Ekf f;
  ASSERT_EQ(f.attitude(0, 0.0, 0.0, 179.0 * kDeg, 0.01, 2.0 * kDeg), ego::EkfStatus::Accepted);
  ASSERT_EQ(f.attitude(at(0.1), 0.0, 0.0, -179.0 * kDeg, 0.01, 2.0 * kDeg), ego::EkfStatus::Accepted);
  EXPECT_NEAR(std::abs(f.state()[ego::kYaw]), kPi, 1.5 * kDeg);  // near 180, not 0
  ASSERT_EQ(f.course(at(0.2), 178.0 * kDeg, 2.0 * kDeg), ego::EkfStatus::Accepted);
  EXPECT_LE(std::abs(f.state()[ego::kYaw]), kPi);
  EXPECT_NEAR(ego::nwu_yaw_from_course_deg(90.0), -kPi / 2.0, 1e-12);   // east: a right turn from north
  EXPECT_NEAR(ego::nwu_yaw_from_course_deg(270.0), kPi / 2.0, 1e-12);   // west
}

TEST(EgomotionEkf, FrameConversionsAgreeWithTheirRotations) {
  // A body yawed to the north-east, pitched and rolled, in ENU: the same body in NWU.
  const Eigen::Vector3d enu(0.2, -0.1, 45.0 * kDeg);
  const Eigen::Vector3d nwu = ego::nwu_euler_from_enu(enu);
  auto rot = [](const Eigen::Vector3d& rpy) {
    return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX())).toRotationMatrix();
  };
  Eigen::Matrix3d nwu_from_enu;
  nwu_from_enu << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  EXPECT_TRUE(rot(nwu).isApprox(nwu_from_enu * rot(enu), 1e-12));
  // NED with front-right-down body axes.
  const Eigen::Vector3d ned(0.2, -0.1, 45.0 * kDeg);
  const Eigen::Matrix3d s = Eigen::Vector3d(1, -1, -1).asDiagonal();
  EXPECT_TRUE(rot(ego::nwu_euler_from_ned(ned)).isApprox(s * rot(ned) * s, 1e-12));
  // The local frame: 0.001 deg of latitude north is about 111 m north, of longitude east at
  // 57.68 deg N about 59.6 m west negative.
  const ego::LocalFrame lf(57.68, 11.88, 50.0);
  const Eigen::Vector3d n = lf.to_nwu(57.681, 11.88, 50.0);
  EXPECT_NEAR(n.x(), 111.4, 0.2);
  EXPECT_NEAR(n.y(), 0.0, 1e-6);
  const Eigen::Vector3d e = lf.to_nwu(57.68, 11.881, 50.0);
  EXPECT_NEAR(e.y(), -59.7, 0.2);
  EXPECT_NEAR(e.z(), 0.0, 1e-3);  // tangent plane: 60 m away it lies 0.3 mm under
  EXPECT_FALSE(ego::LocalFrame(91.0, 0.0, 0.0).valid());
}

TEST(EgomotionEkf, SensorMotionIsTheVehicleMotionSeenFromTheMount) {
  // The vehicle drives 1 m and turns 10 deg; the sensor sits 1.5 m ahead, 0.3 m left, turned
  // 90 deg. A fixed world point, seen from both sensor poses, must map across by the motion.
  const ego::Pose2d prev{10.0, 5.0, 0.4}, cur{10.0 + std::cos(0.4), 5.0 + std::sin(0.4), 0.4 + 10.0 * kDeg};
  const ego::Pose2d mount{1.5, 0.3, kPi / 2.0};
  const ego::Pose2d m = ego::sensor_motion(prev, cur, mount);
  const ego::Pose2d world_point{14.0, 9.0, 0.0};
  const ego::Pose2d in_prev = ego::compose(ego::inverse(ego::compose(prev, mount)), world_point);
  const ego::Pose2d in_cur = ego::compose(ego::inverse(ego::compose(cur, mount)), world_point);
  const ego::Pose2d mapped = ego::compose(m, in_cur);
  EXPECT_NEAR(mapped.x_m, in_prev.x_m, 1e-12);
  EXPECT_NEAR(mapped.y_m, in_prev.y_m, 1e-12);
  EXPECT_NEAR(m.yaw_rad, 10.0 * kDeg, 1e-12);
}

TEST(EgomotionEkf, FollowsTheXsensOwnSolutionInFourRealCaptures) {
  // Xsens MTi-G captures (../shared/data/imu-xsens-mtdata2 1-4: one second at 100 Hz, the
  // unit standing on its side, yaw near 180 deg in ENU): rates of turn, the device's Euler
  // angles, LatLon + ellipsoid height and velocity through xbus.hpp into the filter.
  for (int capture = 1; capture <= 4; ++capture) {
    SCOPED_TRACE(capture);
    const auto bytes = read_bytes(std::string(TERRAIND_DATA_DIR) + "/imu-xsens-mtdata2/" +
                                  std::to_string(capture) + "/output.bin");
    xbus::Framer framer;
    ego::Ekf f;
    ego::LocalFrame frame;
    Eigen::Vector3d last_rpy = Eigen::Vector3d::Zero(), last_fix = Eigen::Vector3d::Zero();
    bool have_rpy = false, have_fix = false;
    std::size_t messages = 0, done = 0;
    std::uint32_t first_tick = 0;
    while (done < bytes.size()) {
      done += framer.write(bytes.data() + done, bytes.size() - done);
      xbus::Message msg;
      while (framer.next(msg)) {
        if (msg.mid != static_cast<std::uint8_t>(xbus::Mid::MtData2)) continue;
        xbus::MtData2 d;
        ASSERT_EQ(xbus::parse_mtdata2(msg.payload, d).status, xbus::Status::Ok);
        ASSERT_TRUE(d.has_sample_time_fine);
        if (messages++ == 0) first_tick = d.sample_time_fine;
        const std::int64_t t = static_cast<std::int64_t>(d.sample_time_fine - first_tick) * 100'000;  // 10 kHz
        if (d.rate_of_turn.present) {
          const auto& w = d.rate_of_turn.v;
          EXPECT_EQ(f.rates(t, {w[0], w[1], w[2]}), ego::EkfStatus::Accepted);
        }
        if (d.euler_angles.present) {
          ASSERT_EQ(xbus::frame_of(d.euler_angles.xdi), xbus::Frame::EastNorthUp);
          const auto& e = d.euler_angles.v;
          last_rpy = ego::nwu_euler_from_enu({e[0] * kDeg, e[1] * kDeg, e[2] * kDeg});
          have_rpy = true;
          EXPECT_EQ(f.attitude(t, last_rpy.x(), last_rpy.y(), last_rpy.z(), 0.5 * kDeg, 2.0 * kDeg),
                    ego::EkfStatus::Accepted);
        }
        if (d.lat_lon.present && d.altitude_ellipsoid.present) {
          if (!frame.valid()) frame = ego::LocalFrame(d.lat_lon.v[0], d.lat_lon.v[1], d.altitude_ellipsoid.v[0]);
          last_fix = frame.to_nwu(d.lat_lon.v[0], d.lat_lon.v[1], d.altitude_ellipsoid.v[0]);
          have_fix = true;
          EXPECT_EQ(f.position(t, last_fix, 1.0, 2.0), ego::EkfStatus::Accepted);
        }
        if (d.velocity.present && have_rpy) {
          ASSERT_EQ(xbus::frame_of(d.velocity.xdi), xbus::Frame::EastNorthUp);
          // Speed along the body's x axis: the NWU velocity onto the heading.
          const Eigen::Vector3d v_nwu(d.velocity.v[1], -d.velocity.v[0], d.velocity.v[2]);
          const double along = v_nwu.x() * std::cos(last_rpy.z()) + v_nwu.y() * std::sin(last_rpy.z());
          EXPECT_EQ(f.speed(t, along, 0.1), ego::EkfStatus::Accepted);
        }
      }
    }
    EXPECT_EQ(messages, 100U);
    EXPECT_EQ(framer.counters().bad_checksum, 0U);
    ASSERT_TRUE(have_rpy && have_fix);
    // The device's own solution wanders by up to 0.4 deg within the second while the gyro
    // says it stands still; the filter follows it within the sigma it was given.
    EXPECT_NEAR(wrap(f.state()[ego::kRoll] - last_rpy.x()), 0.0, 0.5 * kDeg);
    EXPECT_NEAR(f.state()[ego::kPitch] - last_rpy.y(), 0.0, 0.5 * kDeg);
    EXPECT_NEAR(wrap(f.state()[ego::kYaw] - last_rpy.z()), 0.0, 2.0 * kDeg);
    EXPECT_LT((f.state().segment<3>(ego::kX) - last_fix).head<2>().norm(), 1.0);
    EXPECT_LT(std::abs(f.state()[ego::kV]), 0.1);  // it stands still
    for (auto k : {ego::EkfInput::Rates, ego::EkfInput::Attitude, ego::EkfInput::Position, ego::EkfInput::Speed}) {
      EXPECT_EQ(f.counts(k).gated + f.counts(k).stale + f.counts(k).invalid, 0U) << ego::to_string(k);
    }
  }
}

TEST(EgomotionEkf, PredictsTheNextFixOfARealDgpsDrive) {
  // A DGPS receiver in a car turning at 4.8 m/s (9.4 knots; ../shared/data/gnss-nmea/
  // rst39.log): GGA at 10 Hz, RMC with speed and course at 1 Hz, through nmea.hpp. Before each
  // fix the filter predicts where it will be (no gyro: the turn comes from the fixes); holding
  // the last fix would be off by the 0.5 m driven since (measured: 0.12 m against 0.48 m).
  const auto bytes = read_bytes(std::string(TERRAIND_DATA_DIR) + "/gnss-nmea/rst39.log");
  nmea::LineAssembler lines;
  ego::Ekf f;
  ego::LocalFrame frame;
  Eigen::Vector2d last{0.0, 0.0};
  double sq_pred = 0.0, sq_hold = 0.0;
  int scored = 0, fixes = 0, rmcs = 0;
  for (const std::uint8_t b : bytes) {
    if (!lines.push(b)) continue;
    nmea::Sentence s;
    if (nmea::parse_sentence(lines.data(), lines.size(), s) != nmea::Status::Ok) continue;
    if (s.kind == nmea::Formatter::Gga && s.gga.has_position && s.gga.quality > 0) {
      const std::int64_t t = s.gga.time.ns_of_day();
      if (!frame.valid()) frame = ego::LocalFrame(s.gga.lat_deg, s.gga.lon_deg, 0.0);
      const Eigen::Vector3d p = frame.to_nwu(s.gga.lat_deg, s.gga.lon_deg, 0.0);
      if (f.position_known() && rmcs > 0) {
        ASSERT_EQ(f.predict_to(t), ego::EkfStatus::Accepted);
        sq_pred += (f.state().head<2>() - p.head<2>()).squaredNorm();
        sq_hold += (last - p.head<2>()).squaredNorm();
        ++scored;
      }
      EXPECT_EQ(f.position(t, p, 0.5, 0.0), ego::EkfStatus::Accepted) << fixes;
      last = p.head<2>();
      ++fixes;
    }
    if (s.kind == nmea::Formatter::Rmc && s.rmc.valid && s.rmc.has_speed && s.rmc.has_course) {
      const std::int64_t t = s.rmc.time.ns_of_day();
      if (rmcs > 0) {
        ASSERT_EQ(f.predict_to(t), ego::EkfStatus::Accepted);
        EXPECT_NEAR(f.state()[ego::kV], s.rmc.speed_mps, 0.6) << "the speed it had predicted";
      }
      EXPECT_EQ(f.speed(t, s.rmc.speed_mps, 0.2), ego::EkfStatus::Accepted);
      EXPECT_NE(f.course(t, ego::nwu_yaw_from_course_deg(s.rmc.course_deg), 3.0 * kDeg), ego::EkfStatus::Invalid);
      ++rmcs;
    }
  }
  EXPECT_GE(fixes, 30);
  EXPECT_GE(rmcs, 3);
  ASSERT_GE(scored, 20);
  const double pred = std::sqrt(sq_pred / scored), hold = std::sqrt(sq_hold / scored);
  EXPECT_LT(pred, 0.35 * hold) << "predicted " << pred << " m, last fix " << hold << " m";
  EXPECT_EQ(f.counts(ego::EkfInput::Position).gated, 0U);
}

TEST(EgomotionEkf, NavigatorGivesTheSensorMotionBetweenScansAndStillTakesLateInputs) {
  // 10 m/s straight north, scans 0.1 s apart; the lidar is mounted turned 90 deg to the left,
  // so the vehicle's forward is the sensor's -y: the motion that maps the current scan into
  // the previous one is 1 m along -y.
  ego::NavigatorConfig c;
  c.mount = {1.0, 0.0, kPi / 2.0};
  ego::Navigator nav(c);
  using K = ego::NavKind;
  ASSERT_EQ(nav.feed({K::Attitude, 0, {0.0, 0.0, 0.0}, 0.01, 0.01}), ego::EkfStatus::Accepted);
  ASSERT_EQ(nav.feed({K::Speed, 0, {10.0, 0.0, 0.0}, 0.1, 0.0}), ego::EkfStatus::Accepted);
  ego::Pose2d m;
  EXPECT_FALSE(nav.motion_to_scan(at(0.05), m));  // no previous scan yet
  ASSERT_EQ(nav.feed({K::Rates, at(0.02), {0.0, 0.0, 0.0}, 0.0, 0.0}), ego::EkfStatus::Accepted);  // late: before the scan
  ASSERT_EQ(nav.feed({K::Rates, at(0.1), {0.0, 0.0, 0.0}, 0.0, 0.0}), ego::EkfStatus::Accepted);
  ASSERT_TRUE(nav.motion_to_scan(at(0.15), m));
  EXPECT_NEAR(m.x_m, 0.0, 1e-9);
  EXPECT_NEAR(m.y_m, -1.0, 1e-9);
  EXPECT_NEAR(m.yaw_rad, 0.0, 1e-12);
  EXPECT_EQ(nav.ekf().counts(ego::EkfInput::Rates).stale, 0U);
  // The inputs stop: more than max_input_age_s (1.5 s) later the navigator no longer tells
  // (the scan matcher's own guess).
  EXPECT_TRUE(nav.motion_to_scan(at(1.55), m));
  EXPECT_FALSE(nav.motion_to_scan(at(1.65), m));
  EXPECT_EQ(nav.guesses(), 2U);
  // A fix that is no place on earth is counted by the filter as invalid.
  EXPECT_EQ(nav.feed({K::Fix, at(1.8), {95.0, 0.0, 0.0}, 1.0, 0.0}), ego::EkfStatus::Invalid);
}

TEST(EgomotionEkf, AFixThatPullsThePoseIsNoMotionBetweenScans) {
  // Driving at 10 m/s, scans 0.1 s apart; a fix 5 m off to the side arrives between two scans
  // and pulls the filter's pose. The motion between the scans stays the 1 m driven.
  ego::Navigator nav(ego::NavigatorConfig{});
  using K = ego::NavKind;
  ASSERT_EQ(nav.feed({K::Attitude, 0, {0.0, 0.0, 0.0}, 0.01, 0.01}), ego::EkfStatus::Accepted);
  ASSERT_EQ(nav.feed({K::Speed, 0, {10.0, 0.0, 0.0}, 0.1, 0.0}), ego::EkfStatus::Accepted);
  ASSERT_EQ(nav.feed({K::Fix, 0, {57.68, 11.88, NAN}, 5.0, 0.0}), ego::EkfStatus::Accepted);
  ego::Pose2d m;
  EXPECT_FALSE(nav.motion_to_scan(at(0.1), m));
  const ego::LocalFrame lf(57.68, 11.88, 0.0);
  // 5 m west of where the filter has the vehicle at 0.15 s (1.5 m north of the start).
  double lat = 57.68, lon = 11.88;
  for (int i = 0; i < 50; ++i) {  // find the geodetic point 1.5 m north, 5 m west
    const Eigen::Vector3d p = lf.to_nwu(lat, lon, 0.0);
    lat += (1.5 - p.x()) / 111'000.0;
    lon -= (5.0 - p.y()) / 59'600.0;
  }
  ASSERT_EQ(nav.feed({K::Fix, at(0.15), {lat, lon, NAN}, 5.0, 0.0}), ego::EkfStatus::Accepted);
  EXPECT_GT(std::abs(nav.ekf().state()[ego::kY]), 1.0);  // the state was pulled west
  ASSERT_TRUE(nav.motion_to_scan(at(0.2), m));
  EXPECT_NEAR(m.x_m, 1.0, 1e-6);
  EXPECT_NEAR(m.y_m, 0.0, 1e-6);
}

namespace {

/// An RMC sentence (status A, speed in knots, course clockwise from north) with its checksum,
/// through the project's NMEA parser.
nmea::Rmc rmc(double speed_mps, double course_deg) {
  char body[128];
  std::snprintf(body, sizeof body, "GPRMC,120000.00,A,5043.6000,N,00707.2000,E,%.3f,%.2f,181226,,,A",
                speed_mps * 3600.0 / 1852.0, course_deg);
  unsigned sum = 0;
  for (const char* p = body; *p != 0; ++p) sum ^= static_cast<unsigned char>(*p);
  char line[160];
  const int n = std::snprintf(line, sizeof line, "$%s*%02X\r\n", body, sum);
  nmea::Sentence s;
  EXPECT_EQ(nmea::parse_sentence(reinterpret_cast<const std::uint8_t*>(line), static_cast<std::size_t>(n), s),
            nmea::Status::Ok)
      << line;
  EXPECT_EQ(s.kind, nmea::Formatter::Rmc);
  return s.rmc;
}

}  // namespace

TEST(EgomotionEkf, NavigatorTellsReversingFromTheCourseAgainstItsHeading) {
  // North at 3 m/s for 10 s, back south at 2 m/s for 10 s (the GPS course now points south),
  // north again at 3 m/s for 5 s: gyro rates of a vehicle that never turns at 100 Hz, RMC at
  // 1 Hz (course first, then speed, as the GPS reader puts them). The vehicle ends 30 - 20 +
  // 15 = 25 m north of its start, still facing north. The plain filter, given the same
  // measurements as they come, refuses the southward courses, then turns its yaw round and
  // drives on north.
  ego::Navigator nav(ego::NavigatorConfig{});
  ego::Ekf plain{ego::EkfConfig{}};
  std::int64_t t = 0;
  auto phase = [&](double speed, double course_deg, double seconds) {
    for (int k = 0; k < static_cast<int>(seconds * 100.0); ++k) {
      t += kSecond / 100;
      nav.feed({ego::NavKind::Rates, t, {0.0, 0.0, 0.0}, 0.0, 0.0});
      plain.rates(t, Eigen::Vector3d::Zero());
      if (k % 100 != 0) continue;
      const nmea::Rmc r = rmc(speed, course_deg);
      ASSERT_TRUE(r.has_speed && r.has_course);
      const double yaw = ego::nwu_yaw_from_course_deg(r.course_deg);
      nav.feed({ego::NavKind::Course, t, {yaw, 0, 0}, 3.0 * kDeg, 0.0});
      nav.feed({ego::NavKind::Speed, t, {r.speed_mps, 0, 0}, 0.3, 0.0});
      plain.course(t, yaw, 3.0 * kDeg);
      plain.speed(t, r.speed_mps, 0.3);
    }
  };
  phase(3.0, 0.0, 10.0);
  EXPECT_FALSE(nav.reversing());
  phase(2.0, 180.0, 10.0);
  EXPECT_TRUE(nav.reversing());
  EXPECT_LT(nav.ekf().state()(ego::kV), -1.5);
  // 30 m forth, 20 m back (the step from +3 to -2 m/s between two sentences takes a second)
  EXPECT_NEAR(nav.ekf().state()(ego::kX), 10.0, 3.0);
  EXPECT_NEAR(wrap(nav.ekf().state()(ego::kYaw)), 0.0, 2.0 * kDeg);
  // the plain filter faces south and drives forwards: the scan matcher would be told the
  // sensor moves ahead while it backs away
  EXPECT_NEAR(std::abs(wrap(plain.state()(ego::kYaw))), kPi, 5.0 * kDeg);
  EXPECT_GT(plain.state()(ego::kV), 1.5);
  phase(3.0, 0.0, 5.0);
  EXPECT_FALSE(nav.reversing());
  EXPECT_EQ(nav.direction_changes(), 2U);
  EXPECT_NEAR(nav.ekf().state()(ego::kX), 25.0, 1.5);
  EXPECT_NEAR(nav.ekf().state()(ego::kY), 0.0, 0.1);
  EXPECT_NEAR(wrap(nav.ekf().state()(ego::kYaw)), 0.0, 2.0 * kDeg);  // never turned round
  EXPECT_NEAR(nav.ekf().state()(ego::kV), 3.0, 0.3);
  // every course agreed with the heading once its direction was known
  EXPECT_EQ(nav.ekf().counts(ego::EkfInput::Course).gated, 0U);
}

TEST(EgomotionEkf, NavigatorTakesFirstCoursesAsForwardAndForgetsTheDirectionOnARestart) {
  // Until the yaw is known, forwards: the first course sets it.
  ego::Navigator nav(ego::NavigatorConfig{});
  std::int64_t t = 0;
  auto second = [&] {  // a second of gyro rates of a vehicle that does not turn
    for (int k = 0; k < 100; ++k) {
      t += kSecond / 100;
      nav.feed({ego::NavKind::Rates, t, {0.0, 0.0, 0.0}, 0.0, 0.0});
    }
  };
  second();
  nav.feed({ego::NavKind::Course, t, {kPi, 0, 0}, 3.0 * kDeg, 0.0});
  nav.feed({ego::NavKind::Speed, t, {2.0, 0, 0}, 0.3, 0.0});
  EXPECT_FALSE(nav.reversing());
  EXPECT_NEAR(nav.ekf().state()(ego::kV), 2.0, 1e-6);
  // between 80 and 100 deg off the direction stays
  second();
  nav.feed({ego::NavKind::Course, t, {kPi - 95.0 * kDeg, 0, 0}, 3.0 * kDeg, 0.0});
  EXPECT_FALSE(nav.reversing());
  second();
  nav.feed({ego::NavKind::Course, t, {0.0, 0, 0}, 3.0 * kDeg, 0.0});  // half a turn: backwards
  EXPECT_TRUE(nav.reversing());
  second();
  nav.feed({ego::NavKind::Course, t, {-95.0 * kDeg, 0, 0}, 3.0 * kDeg, 0.0});
  EXPECT_TRUE(nav.reversing());  // 85 deg from the reversed course: still backwards
  // a silence longer than max_gap_s restarts the filter: the direction is forgotten too
  t += 20 * kSecond;
  nav.feed({ego::NavKind::Speed, t, {2.0, 0, 0}, 0.3, 0.0});
  EXPECT_FALSE(nav.reversing());
  EXPECT_EQ(nav.ekf().restarts(), 1U);
  EXPECT_NEAR(nav.ekf().state()(ego::kV), 2.0, 1e-6);
}

TEST(EgomotionEkf, PulsesOfAGroundSpeedRadarBecomeSpeeds) {
  // 40 pulses a metre, two edges a pulse: 5 m/s is 400 edges a second. Windows of 0.2 s.
  ego::PulseSpeed p(40.0, 0.2);
  double v = 0.0;
  EXPECT_FALSE(p.update(1000, at(1.0), v));  // the first poll starts the count
  EXPECT_FALSE(p.update(1040, at(1.1), v));  // the window is not full yet
  ASSERT_TRUE(p.update(1080, at(1.2), v));
  EXPECT_NEAR(v, 80.0 / 2.0 / 40.0 / 0.2, 1e-12);  // 5 m/s
  ASSERT_TRUE(p.update(1080, at(1.5), v));
  EXPECT_DOUBLE_EQ(v, 0.0);  // standing
  EXPECT_FALSE(p.update(10, at(1.8), v));  // the counter went back (a re-opened line): start again
  ASSERT_TRUE(p.update(170, at(2.0), v));
  EXPECT_NEAR(v, 160.0 / 2.0 / 40.0 / 0.2, 1e-12);  // 10 m/s
}

// The covariance follows the motion model's Jacobian: a pure turn rotates the tilt (roll,
// pitch) errors into each other, d(roll rate)/d(pitch) = +w and d(pitch rate)/d(roll) = -w at
// level attitude, so an isotropic tilt uncertainty stays isotropic and uncorrelated. A wrong
// sign of either entry correlates them by 2 sigma^2 w dt.
TEST(EgomotionEkf, ATurnKeepsAnIsotropicTiltUncertaintyUncorrelated) {
  ego::Ekf f;
  const double sigma = 0.1, w = 0.5;
  ASSERT_EQ(f.attitude(0, 0.0, 0.0, 0.0, sigma, sigma), ego::EkfStatus::Accepted);
  for (int k = 0; k <= 10; ++k) ASSERT_EQ(f.rates(at(k * 0.01), Eigen::Vector3d(0.0, 0.0, w)), ego::EkfStatus::Accepted);
  const auto& p = f.covariance();
  EXPECT_NEAR(f.state()[ego::kYaw], w * 0.1, 1e-9);
  EXPECT_LT(std::abs(p(ego::kPitch, ego::kRoll)), 1e-5) << p(ego::kPitch, ego::kRoll);
  EXPECT_NEAR(p(ego::kRoll, ego::kRoll), p(ego::kPitch, ego::kPitch), 1e-6);
  EXPECT_GE(p(ego::kRoll, ego::kRoll), sigma * sigma);
}
