// HDL-64E S2/S3 status cycle (see unit_status.hpp and docs/ingestion.md, "Status cycle").
// Every multi-byte value is assembled byte by byte, low byte first, as the manual lists them.
#include "terraind/hal/velodyne/unit_status.hpp"
#include "../byte_order.hpp"

#include <numbers>

namespace terraind::hal::velodyne {

namespace {

constexpr std::uint8_t kTypeWarning = 'W';
constexpr std::uint8_t kTypeReturnMode = 0xF9;
constexpr std::uint8_t kTypePowerLevel = 0xF8;
constexpr std::uint8_t kTypeFovEndLow = 0xFA;
constexpr std::uint8_t kTypeFovEndHigh = 0xFB;
constexpr std::uint8_t kTypeFovStartLow = 0xFC;
constexpr std::uint8_t kTypeFovStartHigh = 0xFD;
constexpr std::uint8_t kTypeRpmLow = 0xFE;
constexpr std::uint8_t kTypeRpmHigh = 0xFF;

constexpr std::size_t kHeaderBytes = 7;      // cycle 1: "UNIT#", upper and lower threshold
constexpr std::size_t kLaserDataBytes = 21;  // three cycles of corrections per laser
constexpr std::size_t kTailOffset = kStatusCalibrationBytes - 28;  // cycles 257..260

using bytes::le16;
inline std::int16_t s16(const std::uint8_t* p) { return static_cast<std::int16_t>(le16(p)); }

/// Place of a calibration-stream byte inside its 7-byte cycle, from its status type alone
/// (manual table "Status Value Types"); -1 for a type that carries no stream byte.
int stream_slot(std::uint8_t type) {
  if (type >= '1' && type <= '7') return type - '1';
  switch (type) {
    case kTypeWarning: return 0;
    case kTypeRpmLow: return 0;
    case kTypeRpmHigh: return 1;
    case kTypeFovStartLow: return 2;
    case kTypeFovStartHigh: return 3;
    case kTypeFovEndLow: return 4;
    case kTypeFovEndHigh: return 5;
    case kTypeReturnMode: return 2;
    case kTypePowerLevel: return 4;
    default: return -1;
  }
}

void apply_warning(std::uint8_t v, UnitStatus& s) {
  s.warning_known = true;
  s.warning_bits = v;
  s.lens_contaminated = (v & 0x01U) != 0;
  s.too_hot = (v & 0x02U) != 0;
  s.too_cold = (v & 0x04U) != 0;
  s.pps_present = (v & 0x20U) != 0;
  s.gps_time_present = (v & 0x40U) != 0;
}

/// One byte of the calibration stream in its slot. A pass starts at 'U' of type '1' and is
/// given up when a byte arrives out of place (a lost packet shifts everything after it).
void collect(int slot, std::uint8_t type, std::uint8_t value, UnitStatus& s) {
  static constexpr std::array<std::uint8_t, 5> kUnit = {'U', 'N', 'I', 'T', '#'};
  if (!s.stream_open) {
    if (type == '1' && value == 'U') {
      s.stream_open = true;
      s.stream_pos = 0;
    } else {
      return;
    }
  }
  const bool in_place = static_cast<std::size_t>(slot) == s.stream_pos % kStatusCycleBytes;
  const bool in_header = s.stream_pos < kUnit.size();
  if (!in_place || (in_header && value != kUnit[s.stream_pos])) {
    // Past "UNIT#" a byte out of place means a lost packet; before it, a value that merely
    // looked like the 'U' of "UNIT#".
    if (!in_header) ++s.calibration_sync_losses;
    s.stream_open = false;
    s.stream_pos = 0;
    if (type == '1' && value == 'U') {  // the byte that broke the pass may open the next
      s.stream_open = true;
    } else {
      return;
    }
  }
  s.stream[s.stream_pos++] = value;
  if (s.stream_pos == kStatusCalibrationBytes) {
    s.calibration = decode_unit_calibration(s.stream.data(), s.stream.size());
    ++s.calibration_sets;
    if (s.calibration.crc_ok) {
      s.calibration_valid = true;
    } else {
      ++s.calibration_crc_failures;
    }
    s.stream_open = false;
    s.stream_pos = 0;
  }
}

/// The status CRC register (polynomial 0x8005, MSB first) carried on over `size` more bytes.
std::uint16_t crc16_update(std::uint16_t crc, const std::uint8_t* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (data[i] << 8));
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x8000U) != 0 ? static_cast<std::uint16_t>((static_cast<unsigned>(crc) << 1U) ^ 0x8005U)
                                 : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

}  // namespace

std::uint16_t status_crc16(const std::uint8_t* data, std::size_t size) { return crc16_update(0, data, size); }

std::uint16_t unit_calibration_crc(const std::uint8_t* stream, std::size_t size) {
  if (stream == nullptr || size < kStatusCalibrationBytes) return 0;
  // Same register as status_crc16, fed laser by laser (no concatenated copy needed).
  std::uint16_t crc = 0;
  for (std::size_t l = 0; l < 64; ++l) {
    crc = crc16_update(crc, stream + kHeaderBytes + l * kStatusBytesPerLaser + 1, kLaserDataBytes - 1);
  }
  return crc;
}

UnitCalibration decode_unit_calibration(const std::uint8_t* st, std::size_t size) {
  UnitCalibration u;
  if (st == nullptr || size < kStatusCalibrationBytes) return u;
  u.upper_block_threshold = st[5];
  u.lower_block_threshold = st[6];
  for (std::size_t l = 0; l < 64; ++l) {
    const std::uint8_t* p = st + kHeaderBytes + l * kStatusBytesPerLaser;
    UnitLaserCalibration& c = u.lasers[l];
    c.laser_id = p[0];
    c.vert_correction_deg = s16(p + 1) / 100.0;
    c.rot_correction_deg = s16(p + 3) / 100.0;
    c.dist_correction_m = s16(p + 5) / 1000.0;  // int16 / 10 gives cm: the raw unit is mm
    c.dist_correction_x_m = s16(p + 7) / 1000.0;
    c.dist_correction_y_m = s16(p + 9) / 1000.0;
    c.vert_offset_m = s16(p + 11) / 1000.0;
    c.horiz_offset_m = s16(p + 13) / 1000.0;
    c.focal_distance_m = s16(p + 15) / 1000.0;
    c.focal_slope = s16(p + 17) / 10.0;
    c.min_intensity = p[19];
    c.max_intensity = p[20];
  }
  const std::uint8_t* t = st + kTailOffset;
  u.calibration_year = t[0];
  u.calibration_month = t[1];
  u.calibration_day = t[2];
  u.calibration_hour = t[3];
  u.calibration_minute = t[4];
  u.calibration_second = t[5];
  u.humidity_pct = t[6];
  u.motor_rpm = s16(t + 7);
  u.fov_start_cdeg = le16(t + 9);
  u.fov_end_cdeg = le16(t + 11);
  u.real_life_hours = le16(t + 13);
  for (std::size_t i = 0; i < 4; ++i) {
    u.ip_source[i] = t[15 + i];
    u.ip_destination[i] = t[19 + i];
  }
  u.multiple_return_status = t[23];
  u.power_level_status = t[25];
  u.crc_stored = le16(t + 26);
  u.crc_computed = unit_calibration_crc(st, size);
  // S2 units store the stream length (1820) where the S3 stores its CRC.
  u.crc_ok = u.crc_stored == u.crc_computed || u.crc_stored == kStatusCalibrationBytes;
  return u;
}

bool apply_status_byte(std::uint8_t type, std::uint8_t value, UnitStatus& s) {
  ++s.status_bytes;
  const std::uint8_t prev_type = s.last_type;
  s.last_type = type;
  s.last_value = value;
  switch (type) {
    case 'H': s.gps_hours = value; return true;
    case 'M': s.gps_minutes = value; return true;
    case 'S': s.gps_seconds = value; return true;
    case 'D': s.gps_day = value; return true;
    case 'N': s.gps_month = value; return true;
    case 'Y': s.gps_year = value; return true;
    case 'G': s.gps_status = value; return true;
    case 'T': s.temperature_c = value; return true;
    case 'V': s.firmware_version = value; return true;
    default: break;
  }
  const int slot = stream_slot(type);
  if (slot < 0) {
    ++s.unknown_status_types;
    return false;
  }
  if (type >= '1' && type <= '7') {
    const auto k = static_cast<std::size_t>(type - '1');
    ++s.calibration_bytes[k];
    s.last_calibration_value[k] = value;
  }
  switch (type) {
    case kTypeWarning: apply_warning(value, s); break;
    case kTypeReturnMode:
      s.multiple_return_status = value;
      if (value <= 2) {
        s.return_mode_known = true;
        s.return_mode = value == 0 ? ReturnMode::Strongest
                                   : (value == 1 ? ReturnMode::Last : ReturnMode::Dual);
      } else {
        ++s.bad_return_status;
      }
      break;
    case kTypePowerLevel:
      s.power_level_known = true;
      s.power_level_status = value;
      break;
    case kTypeRpmHigh:
      // Low and high bytes travel in consecutive packets; a pair split by a lost packet is
      // not assembled.
      if (prev_type == kTypeRpmLow) {
        s.motor_rpm = static_cast<std::int16_t>(s.pending_value | (value << 8));
        s.motor_rpm_known = true;
      }
      break;
    case kTypeFovStartHigh:
      if (prev_type == kTypeFovStartLow) {
        s.fov_start_cdeg = static_cast<std::uint16_t>(s.pending_value | (value << 8));
      }
      break;
    case kTypeFovEndHigh:
      if (prev_type == kTypeFovEndLow) {
        s.fov_end_cdeg = static_cast<std::uint16_t>(s.pending_value | (value << 8));
        s.fov_known = true;
      }
      break;
    default: break;
  }
  s.pending_type = type;
  s.pending_value = value;
  collect(slot, type, value, s);
  return true;
}

Calibration to_calibration(const UnitCalibration& u) {
  constexpr double kRad = std::numbers::pi / 180.0;
  Calibration c;
  c.source = "unit status cycle";
  c.lasers.resize(64);
  for (std::size_t i = 0; i < 64; ++i) {
    const UnitLaserCalibration& s = u.lasers[i];
    LaserCalibration& l = c.lasers[i];
    l.rot_correction_rad = s.rot_correction_deg * kRad;
    l.vert_correction_rad = s.vert_correction_deg * kRad;
    l.dist_correction_m = s.dist_correction_m;
    l.two_pt_correction = s.dist_correction_x_m != 0.0 || s.dist_correction_y_m != 0.0;
    l.dist_correction_x_m = s.dist_correction_x_m;
    l.dist_correction_y_m = s.dist_correction_y_m;
    l.vert_offset_m = s.vert_offset_m;
    l.horiz_offset_m = s.horiz_offset_m;
    l.focal_distance_m = s.focal_distance_m;
    l.focal_slope = s.focal_slope;
    l.min_intensity = s.min_intensity;
    l.max_intensity = s.max_intensity;
  }
  return c;
}

}  // namespace terraind::hal::velodyne
