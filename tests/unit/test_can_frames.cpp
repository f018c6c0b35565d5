// DriveCommand / Status byte layout and round trips (frames.hpp, docs/can.md).
#include <gtest/gtest.h>

#include <cmath>

#include "terraind/pipeline/vehicle/crc8.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"

using namespace terraind::vehicle;

TEST(CanFrames, DriveCommandLayoutByHand) {
  DriveCommand c;
  c.speed_mps = 3.0;       // 300 = 0x012C
  c.steering_deg = -0.1;   // -10 = 0xFFF6
  c.mode = DriveMode::Stop;
  c.alive_counter = 3;
  std::uint8_t b[8];
  ASSERT_EQ(encode_drive_command(c, 0x100, b), 8U);
  EXPECT_EQ(b[1], 0x13);  // counter 3 in bits 0-3, mode 1 in bits 4-5
  EXPECT_EQ(b[2], 0x2C);
  EXPECT_EQ(b[3], 0x01);
  EXPECT_EQ(b[4], 0xF6);
  EXPECT_EQ(b[5], 0xFF);
  EXPECT_EQ(b[6], 0x00);
  EXPECT_EQ(b[7], 0x00);
  const std::uint8_t covered[] = {0x00, 0x01, 0x13, 0x2C, 0x01, 0xF6, 0xFF, 0x00, 0x00};
  EXPECT_EQ(b[0], crc8_sae_j1850(covered, sizeof(covered)));
}

TEST(CanFrames, DriveCommandRoundTrip) {
  for (int counter = 0; counter < 16; ++counter) {
    for (DriveMode m : {DriveMode::Drive, DriveMode::Stop, DriveMode::EmergencyStop}) {
      DriveCommand c{.speed_mps = 0.37 * counter - 2.0,
                     .steering_deg = -27.5 + 3.3 * counter,
                     .mode = m,
                     .alive_counter = static_cast<std::uint8_t>(counter)};
      std::uint8_t b[8];
      encode_drive_command(c, 0x123, b);
      DriveCommand d;
      ASSERT_EQ(decode_drive_command(b, 8, 0x123, d), FrameStatus::Ok);
      EXPECT_EQ(d.alive_counter, counter);
      EXPECT_EQ(d.mode, m);
      EXPECT_NEAR(d.speed_mps, c.speed_mps, kSpeedStepMps / 2 + 1e-9);
      EXPECT_NEAR(d.steering_deg, c.steering_deg, kSteeringStepDeg / 2 + 1e-9);
      EXPECT_DOUBLE_EQ(d.speed_mps, quantize_speed_mps(c.speed_mps));
    }
  }
}

TEST(CanFrames, DriveCommandRejectsBadInput) {
  DriveCommand c{.speed_mps = 1.0, .steering_deg = 2.0, .mode = DriveMode::Drive, .alive_counter = 5};
  std::uint8_t b[8];
  encode_drive_command(c, 0x100, b);
  DriveCommand d;
  EXPECT_EQ(decode_drive_command(b, 7, 0x100, d), FrameStatus::WrongLength);
  EXPECT_EQ(decode_drive_command(b, 8, 0x101, d), FrameStatus::BadCrc);  // wrong data id
  b[3] ^= 0x40;
  EXPECT_EQ(decode_drive_command(b, 8, 0x100, d), FrameStatus::BadCrc);
  b[3] ^= 0x40;
  b[1] = static_cast<std::uint8_t>(b[1] | 0x30);  // mode 3
  b[0] = e2e_crc(0x100, b, 8);
  EXPECT_EQ(decode_drive_command(b, 8, 0x100, d), FrameStatus::BadMode);
}

TEST(CanFrames, DriveCommandSaturatesAndSanitises) {
  DriveCommand c{.speed_mps = 1e6, .steering_deg = std::nan(""), .mode = DriveMode::Drive};
  std::uint8_t b[8];
  encode_drive_command(c, 0x100, b);
  DriveCommand d;
  ASSERT_EQ(decode_drive_command(b, 8, 0x100, d), FrameStatus::Ok);
  EXPECT_DOUBLE_EQ(d.speed_mps, 327.67);
  EXPECT_DOUBLE_EQ(d.steering_deg, 0.0);
}

TEST(CanFrames, StatusRoundTrip) {
  StatusReport s{.state = SafetyState::Stopped,
                 .reasons = kReasonLidarStale | kReasonResuming,
                 .alive_counter = 14,
                 .deadline_misses = 7,
                 .scan_age_ms = 1234,
                 .template_index = 42,
                 .plan_time_ms = 1.26};
  std::uint8_t b[8];
  encode_status(s, 0x101, b);
  EXPECT_EQ(b[1], 0x2E);
  EXPECT_EQ(b[2], 0x21);
  EXPECT_EQ(b[4], 0xD2);
  EXPECT_EQ(b[5], 0x04);
  EXPECT_EQ(b[7], 13);
  StatusReport d;
  ASSERT_EQ(decode_status(b, 8, 0x101, d), FrameStatus::Ok);
  EXPECT_EQ(d.state, SafetyState::Stopped);
  EXPECT_EQ(d.reasons, s.reasons);
  EXPECT_EQ(d.alive_counter, 14);
  EXPECT_EQ(d.deadline_misses, 7);
  EXPECT_EQ(d.scan_age_ms, 1234);
  EXPECT_EQ(d.template_index, 42);
  EXPECT_NEAR(d.plan_time_ms, 1.3, 1e-9);
  EXPECT_EQ(decode_status(b, 8, 0x100, d), FrameStatus::BadCrc);
}
