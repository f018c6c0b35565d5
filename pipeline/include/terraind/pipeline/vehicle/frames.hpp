// The two frames terraind puts on the vehicle bus (DESIGN.md "CAN", docs/can.md,
// docs/terraind.dbc). Pure byte codecs: explicit little-endian layout, no struct casts.
//
// DriveCommand (default id 0x100, DLC 8), Intel byte order:
//   byte 0      crc            CRC-8/SAE-J1850 over data id (lo, hi) + bytes 1..7
//   byte 1 0-3  alive_counter  +1 mod 16 per frame sent
//   byte 1 4-5  mode           0 drive, 1 stop, 2 emergency stop (3 invalid)
//   byte 1 6-7  reserved, 0
//   bytes 2-3   speed_mps      int16, 0.01 m/s per bit (forward positive)
//   bytes 4-5   steering_deg   int16, 0.01 deg per bit (front-wheel angle, left positive, REP-103)
//   bytes 6-7   reserved, 0
// Status (default id 0x101, DLC 8):
//   byte 0      crc, byte 1 0-3 alive_counter (its own counter)
//   byte 1 4-6  state          0 starting, 1 driving, 2 stopped, 3 emergency stop
//   byte 1 7    reserved, 0
//   byte 2      reasons        bit mask of StopReason
//   byte 3      deadline_misses consecutive misses, saturating at 255
//   bytes 4-5   scan_age_ms    uint16, age of the newest scan, saturating at 65535
//   byte 6      template_index chosen spline template, 255 = none
//   byte 7      plan_time_ms   uint8, 0.1 ms per bit, saturating at 25.5 ms
#pragma once

#include <cstddef>
#include <cstdint>

namespace terraind::vehicle {

inline constexpr std::size_t kFrameBytes = 8;
inline constexpr std::uint32_t kDefaultDriveCommandId = 0x100;
inline constexpr std::uint32_t kDefaultStatusId = 0x101;

enum class DriveMode : std::uint8_t { Drive = 0, Stop = 1, EmergencyStop = 2 };

enum class SafetyState : std::uint8_t { Starting = 0, Driving = 1, Stopped = 2, EmergencyStop = 3 };

/// Why the vehicle is not driving (Status.reasons). Several may hold at once.
enum StopReason : std::uint8_t {
  kReasonNone = 0,
  kReasonLidarStale = 1U << 0,      ///< newest scan older than safety.lidar_timeout_s
  kReasonPlanStale = 1U << 1,       ///< newest plan older than safety.plan_timeout_s
  kReasonDeadlineMisses = 1U << 2,  ///< more than safety.max_consecutive_misses in a row
  kReasonEStop = 1U << 3,           ///< e-stop input active (or unreadable)
  kReasonNoPath = 1U << 4,          ///< the planner found no admissible template
  kReasonResuming = 1U << 5,        ///< conditions clear, waiting safety.resume_after_s
  kReasonBusError = 1U << 6,        ///< sending the previous drive command failed
};

struct DriveCommand {
  double speed_mps = 0.0;
  double steering_deg = 0.0;
  DriveMode mode = DriveMode::Stop;
  std::uint8_t alive_counter = 0;  ///< 0..15
};

struct StatusReport {
  SafetyState state = SafetyState::Starting;
  std::uint8_t reasons = kReasonNone;
  std::uint8_t alive_counter = 0;
  std::uint8_t deadline_misses = 0;
  std::uint16_t scan_age_ms = 0;
  std::uint8_t template_index = 255;
  double plan_time_ms = 0.0;
};

enum class FrameStatus { Ok, WrongLength, BadCrc, BadMode, BadState };
const char* to_string(FrameStatus s);

/// Quantisation steps (one bit) of the physical signals.
inline constexpr double kSpeedStepMps = 0.01;
inline constexpr double kSteeringStepDeg = 0.01;
inline constexpr double kPlanTimeStepMs = 0.1;

/// Writes the 8 bytes of a DriveCommand into `out` (values saturate at the int16 range,
/// NaN becomes 0). Returns kFrameBytes.
std::size_t encode_drive_command(const DriveCommand& c, std::uint16_t data_id, std::uint8_t* out);
/// Checks length and CRC, then decodes. `out` is written only on Ok.
FrameStatus decode_drive_command(const std::uint8_t* data, std::size_t n, std::uint16_t data_id,
                                 DriveCommand& out);

std::size_t encode_status(const StatusReport& s, std::uint16_t data_id, std::uint8_t* out);
FrameStatus decode_status(const std::uint8_t* data, std::size_t n, std::uint16_t data_id,
                          StatusReport& out);

/// The physical value a transmitted signal carries after quantisation (for comparisons).
double quantize_speed_mps(double v);
double quantize_steering_deg(double v);

}  // namespace terraind::vehicle
