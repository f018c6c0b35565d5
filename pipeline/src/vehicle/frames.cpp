// DriveCommand / Status codecs; layout documented in frames.hpp and docs/can.md.
#include "terraind/pipeline/vehicle/frames.hpp"

#include <cmath>

#include "terraind/pipeline/vehicle/crc8.hpp"

namespace terraind::vehicle {

namespace {

std::int16_t to_raw_i16(double v, double step) {
  if (!std::isfinite(v)) return 0;
  const double r = std::round(v / step);
  if (r > 32767.0) return 32767;
  if (r < -32768.0) return -32768;
  return static_cast<std::int16_t>(r);
}

void put_i16(std::uint8_t* p, std::int16_t v) {
  const auto u = static_cast<std::uint16_t>(v);
  p[0] = static_cast<std::uint8_t>(u & 0xFFU);
  p[1] = static_cast<std::uint8_t>(u >> 8);
}
void put_u16(std::uint8_t* p, std::uint16_t u) {
  p[0] = static_cast<std::uint8_t>(u & 0xFFU);
  p[1] = static_cast<std::uint8_t>(u >> 8);
}
std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::int16_t get_i16(const std::uint8_t* p) { return static_cast<std::int16_t>(get_u16(p)); }

}  // namespace

const char* to_string(FrameStatus s) {
  switch (s) {
    case FrameStatus::Ok: return "ok";
    case FrameStatus::WrongLength: return "wrong length (expected 8 bytes)";
    case FrameStatus::BadCrc: return "CRC mismatch";
    case FrameStatus::BadMode: return "invalid mode value";
    case FrameStatus::BadState: return "invalid state value";
  }
  return "?";
}

double quantize_speed_mps(double v) { return to_raw_i16(v, kSpeedStepMps) * kSpeedStepMps; }
double quantize_steering_deg(double v) {
  return to_raw_i16(v, kSteeringStepDeg) * kSteeringStepDeg;
}

std::size_t encode_drive_command(const DriveCommand& c, std::uint16_t data_id, std::uint8_t* out) {
  out[1] = static_cast<std::uint8_t>((c.alive_counter & 0x0FU) |
                                     ((static_cast<unsigned>(c.mode) & 0x03U) << 4));
  put_i16(out + 2, to_raw_i16(c.speed_mps, kSpeedStepMps));
  put_i16(out + 4, to_raw_i16(c.steering_deg, kSteeringStepDeg));
  out[6] = 0;
  out[7] = 0;
  out[0] = e2e_crc(data_id, out, kFrameBytes);
  return kFrameBytes;
}

FrameStatus decode_drive_command(const std::uint8_t* data, std::size_t n, std::uint16_t data_id,
                                 DriveCommand& out) {
  if (n != kFrameBytes) return FrameStatus::WrongLength;
  if (e2e_crc(data_id, data, n) != data[0]) return FrameStatus::BadCrc;
  const unsigned mode = (data[1] >> 4) & 0x03U;
  if (mode > 2) return FrameStatus::BadMode;
  out.alive_counter = static_cast<std::uint8_t>(data[1] & 0x0FU);
  out.mode = static_cast<DriveMode>(mode);
  out.speed_mps = get_i16(data + 2) * kSpeedStepMps;
  out.steering_deg = get_i16(data + 4) * kSteeringStepDeg;
  return FrameStatus::Ok;
}

std::size_t encode_status(const StatusReport& s, std::uint16_t data_id, std::uint8_t* out) {
  out[1] = static_cast<std::uint8_t>((s.alive_counter & 0x0FU) |
                                     ((static_cast<unsigned>(s.state) & 0x07U) << 4));
  out[2] = s.reasons;
  out[3] = s.deadline_misses;
  put_u16(out + 4, s.scan_age_ms);
  out[6] = s.template_index;
  double t = std::isfinite(s.plan_time_ms) ? std::round(s.plan_time_ms / kPlanTimeStepMs) : 0.0;
  if (t < 0.0) t = 0.0;
  if (t > 255.0) t = 255.0;
  out[7] = static_cast<std::uint8_t>(t);
  out[0] = e2e_crc(data_id, out, kFrameBytes);
  return kFrameBytes;
}

FrameStatus decode_status(const std::uint8_t* data, std::size_t n, std::uint16_t data_id,
                          StatusReport& out) {
  if (n != kFrameBytes) return FrameStatus::WrongLength;
  if (e2e_crc(data_id, data, n) != data[0]) return FrameStatus::BadCrc;
  const unsigned state = (data[1] >> 4) & 0x07U;
  if (state > 3) return FrameStatus::BadState;
  out.alive_counter = static_cast<std::uint8_t>(data[1] & 0x0FU);
  out.state = static_cast<SafetyState>(state);
  out.reasons = data[2];
  out.deadline_misses = data[3];
  out.scan_age_ms = get_u16(data + 4);
  out.template_index = data[6];
  out.plan_time_ms = data[7] * kPlanTimeStepMs;
  return FrameStatus::Ok;
}

}  // namespace terraind::vehicle
