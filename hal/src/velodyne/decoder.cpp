// Velodyne data-packet decoding. Wire layout (HDL-64E S2/S3, HDL-32E, VLP-16 manuals):
//   12 blocks x [id u16le, azimuth u16le (0.01 deg), 32 x (distance u16le (2 mm), intensity u8)]
//   then 6 bytes: GPS time u32le (us past the hour) + 2 factory/status bytes.
// Every value is read byte by byte in little-endian order; nothing is cast over the buffer.
#include "terraind/hal/velodyne/decoder.hpp"
#include "../byte_order.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace terraind::hal::velodyne {

namespace {

using bytes::le16;
using bytes::le32;

constexpr std::uint32_t kUsPerHour = 3'600'000'000U;
constexpr std::int64_t kHalfHourUs = 1'800'000'000LL;

// Firing timing (manuals, "Precise point timing"; values in ns).
constexpr std::int64_t kHdl32BlockNs = 46'080;     // 40 firing cycles of 1.152 us
constexpr std::int64_t kHdl32LaserNs = 1'152;
constexpr std::int64_t kVlp16BlockNs = 110'592;    // two firing sequences of 55.296 us
constexpr std::int64_t kVlp16SequenceNs = 55'296;
constexpr std::int64_t kVlp16LaserNs = 2'304;
// HDL-64E S2/S3 (docs/ingestion.md, "Timing"). Upper and lower block fire together, each
// block's lasers in groups of four. The GPS time is written at the end of packet creation
// (S2 manual, appendix G "Ethernet Transmit Timing Table" notes), so the first firing lies
// one packet span before it.
//  - single return: six upper/lower pairs of 48 us; laser k fires 6 us x (k / 4) plus
//    0, 1.26, 2.46, 3.66 us after its pair starts (S2 laser firing table, as used by
//    VeloView's HDL64EAdjustTimeStamp and velodyne_decoder's HDL-64E S2 table);
//  - dual return (S3 "both"): three firings of four blocks, 57.6 us each; laser k fires
//    7.2 us x (k / 4) plus 0, 1.3, 2.5, 3.7 us after its firing starts (S3 laser firing
//    time table; VeloView dual, the Apollo driver's INNER_TIME_64E_S3).
// Original HDL-64E (hdl64e-atwall.pcap): no table is published; about 2600 packets/s of 12
// sequential blocks (32 us per block), lasers taken as spread evenly over the block.
constexpr std::int64_t kHdl64PairNs = 48'000;
constexpr std::int64_t kHdl64GroupNs = 6'000;
constexpr std::array<std::int64_t, 4> kHdl64InGroupNs = {0, 1'260, 2'460, 3'660};
constexpr std::int64_t kHdl64DualFiringNs = 57'600;
constexpr std::int64_t kHdl64DualGroupNs = 7'200;
constexpr std::array<std::int64_t, 4> kHdl64DualInGroupNs = {0, 1'300, 2'500, 3'700};
constexpr std::int64_t kHdl64LegacyBlockNs = 32'000;

}  // namespace

std::optional<Hdl64ReturnMode> parse_hdl64_return_mode(std::string_view name) {
  if (name == "auto") return Hdl64ReturnMode::Auto;
  if (name == "strongest") return Hdl64ReturnMode::Strongest;
  if (name == "last") return Hdl64ReturnMode::Last;
  if (name == "dual") return Hdl64ReturnMode::Dual;
  return std::nullopt;
}

std::optional<SensorModel> parse_sensor_model(std::string_view name) {
  if (name == "hdl64e") return SensorModel::Hdl64e;
  if (name == "hdl32e") return SensorModel::Hdl32e;
  if (name == "vlp16") return SensorModel::Vlp16;
  return std::nullopt;
}

std::int64_t HourClock::to_ns(std::uint32_t us) {
  if (!started_) {
    started_ = true;
    last_us_ = us;
    return static_cast<std::int64_t>(us) * 1000;
  }
  const auto cur = static_cast<std::int64_t>(us);
  const auto last = static_cast<std::int64_t>(last_us_);
  if (cur + kHalfHourUs < last) {
    // The counter went back by more than half an hour: the top of the hour has passed.
    hour_base_us_ += kUsPerHour;
    last_us_ = us;
  } else if (cur > last + kHalfHourUs) {
    // A late packet from before the top of the hour: it belongs to the previous hour.
    return (hour_base_us_ - static_cast<std::int64_t>(kUsPerHour) + cur) * 1000;
  } else {
    last_us_ = us;
  }
  return (hour_base_us_ + cur) * 1000;
}

bool inspect_packet(const std::uint8_t* data, std::size_t size, SensorModel model,
                    PacketInfo& info) {
  info = PacketInfo{};
  if (data == nullptr || size != kDataPacketBytes) return false;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint16_t id = le16(data + b * kBlockBytes);
    if (id == kUpperBlockId) ++info.upper_blocks;
    else if (id == kLowerBlockId) ++info.lower_blocks;
    else ++info.bad_blocks;
  }
  info.s2_pairing = le16(data) == kUpperBlockId && le16(data + kBlockBytes) == kLowerBlockId;
  info.factory_return = data[1204];
  info.factory_product = data[1205];
  info.gps_us_past_hour = le32(data + 1200);
  info.has_gps_time = model != SensorModel::Hdl64e || info.s2_pairing;
  return true;
}

PacketDecoder::PacketDecoder(SensorModel model, const Calibration& cal, const DecoderConfig& cfg)
    : model_(model), cfg_(cfg) {
  const std::size_t need = laser_count(model);
  if (need == 0) throw CalibrationError("decoder: no sensor model given");
  if (cal.size() < need) {
    throw CalibrationError("calibration " + cal.source + " has " + std::to_string(cal.size()) +
                           " lasers, " + std::string(to_string(model)) + " needs " +
                           std::to_string(need));
  }
  distance_lsb_m_ = static_cast<float>(cal.distance_lsb_m);
  min_range_m_ = static_cast<float>(std::max(cfg.min_range_m, 1e-6));
  max_range_m_ = std::isfinite(cfg.max_range_m) ? static_cast<float>(cfg.max_range_m)
                                                : std::numeric_limits<float>::max();
  for (std::size_t i = 0; i < need; ++i) {
    const LaserCalibration& c = cal.lasers[i];
    Laser& l = lasers_[i];
    l.cos_vert = static_cast<float>(std::cos(c.vert_correction_rad));
    l.sin_vert = static_cast<float>(std::sin(c.vert_correction_rad));
    l.cos_rot = static_cast<float>(std::cos(c.rot_correction_rad));
    l.sin_rot = static_cast<float>(std::sin(c.rot_correction_rad));
    // Folded into [-180, 180] degrees, so that one fold of the point azimuth below brings
    // it into 0..35999 whatever a hand-built calibration holds (the loaders reject more).
    const double rot_cdeg = std::remainder(c.rot_correction_rad * 18000.0 / std::numbers::pi, 36000.0);
    l.rot_cdeg = static_cast<std::int32_t>(std::lround(std::isfinite(rot_cdeg) ? rot_cdeg : 0.0));
    l.dist_corr_m = static_cast<float>(c.dist_correction_m);
    l.two_pt = c.two_pt_correction;
    l.dist_corr_x_m = static_cast<float>(c.dist_correction_x_m);
    l.dist_corr_y_m = static_cast<float>(c.dist_correction_y_m);
    l.vert_offset_m = static_cast<float>(c.vert_offset_m);
    l.horiz_offset_m = static_cast<float>(c.horiz_offset_m);
    // Focal intensity correction (VeloView / ROS driver): the formula is in cm with 13100 cm
    // the far end of the range; here the focal distance is in metres, hence 131.
    const double f = 1.0 - c.focal_distance_m / 131.0;
    l.focal_offset = static_cast<float>(256.0 * f * f);
    l.focal_slope = static_cast<float>(c.focal_slope);
    l.intensity_corr = c.focal_slope != 0.0;
    l.min_intensity = static_cast<float>(c.min_intensity);
    l.max_intensity = static_cast<float>(c.max_intensity);
  }
  for (std::size_t a = 0; a < kAzimuthFullTurnCdeg; ++a) {
    const double rad = static_cast<double>(a) * std::numbers::pi / 18000.0;
    trig_az_[a] = {static_cast<float>(std::cos(rad)), static_cast<float>(std::sin(rad))};
  }
  for (std::size_t i = 0; i < kReturnsPerBlock; ++i) {
    const auto k = static_cast<std::int64_t>(i);
    std::int64_t own = 0;
    switch (model) {
      case SensorModel::Hdl32e: own = k * kHdl32LaserNs; break;
      case SensorModel::Vlp16: own = (k % 16) * kVlp16LaserNs + (k / 16) * kVlp16SequenceNs; break;
      default: own = k * kHdl64LegacyBlockNs / 32; break;  // original HDL-64E: even spread
    }
    laser_offset_ns_[kModelSchedule][i] = own;
    laser_offset_ns_[kHdl64Single][i] = (k / 4) * kHdl64GroupNs + kHdl64InGroupNs[i % 4];
    laser_offset_ns_[kHdl64Dual][i] = (k / 4) * kHdl64DualGroupNs + kHdl64DualInGroupNs[i % 4];
  }
}

template <bool kDedupe>
void PacketDecoder::decode_block(const std::uint8_t* block, const std::uint8_t* partner,
                                 std::size_t laser_base, std::size_t lasers,
                                 std::uint32_t azimuth_cdeg, std::uint32_t azimuth2_cdeg,
                                 std::int64_t stamp_ns, const std::int64_t* laser_offset_ns,
                                 std::uint8_t return_index, DecodedPacket& out,
                                 DecodedBlock& b) {
  // Counters live in locals: the byte-sized stores into Point may alias any memory, which
  // would otherwise force the compiler to reload members on every return.
  std::size_t n = out.point_count;
  std::uint64_t zeros = 0, out_of_range = 0, duplicates = 0;
  Point* const dst = out.points.data();
  b.first_point = static_cast<std::uint16_t>(n);
  const std::uint8_t* rec = block + 4;
  [[maybe_unused]] const std::uint8_t* other = kDedupe ? partner + 4 : nullptr;
  const bool vlp = model_ == SensorModel::Vlp16;
  for (std::size_t i = 0; i < kReturnsPerBlock; ++i, rec += 3) {
    const std::uint16_t raw = le16(rec);
    if (raw == 0) {
      ++zeros;
      continue;
    }
    if constexpr (kDedupe) {
      // Manuals (VLP-16, VLP-32C, "Dual Return Mode"): with one echo only, both blocks
      // carry the same data. The copy in the strongest-return block is not a second point.
      const std::uint8_t* o = other + 3 * i;
      if (o[0] == rec[0] && o[1] == rec[1] && o[2] == rec[2]) {
        ++duplicates;
        continue;
      }
    }
    const std::size_t li = laser_base + (vlp ? (i & 15U) : i);
    if (li >= lasers) continue;  // unreachable for the models handled; kept as a bound check
    const Laser& l = lasers_[li];
    const float distance = static_cast<float>(raw) * distance_lsb_m_ + l.dist_corr_m;
    if (!(distance >= min_range_m_) || distance > max_range_m_) {
      ++out_of_range;
      continue;
    }
    // DESIGN.md "Decoded frames": the VLP-16's second firing sequence takes the block
    // azimuth plus half the step to the next block.
    const std::uint32_t az = (vlp && i >= 16) ? azimuth2_cdeg : azimuth_cdeg;
    const float ca = trig_az_[az][0];
    const float sa = trig_az_[az][1];
    // cos/sin(azimuth - rot_correction) by the angle-difference identities.
    const float cos_a = ca * l.cos_rot + sa * l.sin_rot;
    const float sin_a = sa * l.cos_rot - ca * l.sin_rot;
    // Velodyne frame: vx to the right, vy forward (azimuth clockwise from forward).
    float vx = 0.0F, vy = 0.0F, z = 0.0F;
    if (!l.two_pt) {
      const float xy = distance * l.cos_vert - l.vert_offset_m * l.sin_vert;
      vx = xy * sin_a - l.horiz_offset_m * cos_a;
      vy = xy * cos_a + l.horiz_offset_m * sin_a;
      z = distance * l.sin_vert + l.vert_offset_m * l.cos_vert;
    } else {
      // HDL-64E two-point correction: the distance correction is measured at two
      // distances (2.4 m / 25.04 m in x, 1.93 m / 25.04 m in y) and interpolated linearly
      // in |x| and |y| of the uncorrected point (VeloView, ROS velodyne driver).
      const float xy0 = distance * l.cos_vert - l.vert_offset_m * l.sin_vert;
      const float xx = std::abs(xy0 * sin_a - l.horiz_offset_m * cos_a);
      const float yy = std::abs(xy0 * cos_a + l.horiz_offset_m * sin_a);
      const float corr_x = (l.dist_corr_m - l.dist_corr_x_m) * (xx - 2.4F) / (25.04F - 2.4F) +
                           l.dist_corr_x_m - l.dist_corr_m;
      const float corr_y = (l.dist_corr_m - l.dist_corr_y_m) * (yy - 1.93F) / (25.04F - 1.93F) +
                           l.dist_corr_y_m - l.dist_corr_m;
      const float dx = distance + corr_x;
      const float dy = distance + corr_y;
      const float xyx = dx * l.cos_vert - l.vert_offset_m * l.sin_vert;
      const float xyy = dy * l.cos_vert - l.vert_offset_m * l.sin_vert;
      vx = xyx * sin_a - l.horiz_offset_m * cos_a;
      vy = xyy * cos_a + l.horiz_offset_m * sin_a;
      z = dy * l.sin_vert + l.vert_offset_m * l.cos_vert;
    }
    float intensity = static_cast<float>(rec[2]);
    if (l.intensity_corr) {
      const float r = 1.0F - static_cast<float>(raw) / 65535.0F;
      intensity += l.focal_slope * std::abs(l.focal_offset - 256.0F * r * r);
    }
    intensity = std::clamp(intensity, l.min_intensity, l.max_intensity);

    std::int32_t paz = static_cast<std::int32_t>(az) - l.rot_cdeg;
    paz += (paz < 0) ? 36000 : 0;
    paz -= (paz >= 36000) ? 36000 : 0;
    Point p;
    p.x_m = vy;   // REP-103 x forward
    p.y_m = -vx;  // REP-103 y left
    p.z_m = z;
    p.intensity = intensity;
    p.stamp_ns = stamp_ns + laser_offset_ns[i];
    p.azimuth_cdeg = static_cast<std::uint16_t>(paz);
    p.laser = static_cast<std::uint8_t>(li);
    p.return_index = return_index;
    dst[n++] = p;
  }
  out.point_count = n;
  stats_.zero_distance += zeros;
  stats_.out_of_range += out_of_range;
  stats_.dual_duplicates += duplicates;
  b.point_count = static_cast<std::uint16_t>(out.point_count - b.first_point);
}

DecodeStatus PacketDecoder::decode(const std::uint8_t* data, std::size_t size,
                                   std::int64_t arrival_ns, DecodedPacket& out) {
  out.clear();
  out.arrival_ns = arrival_ns;
  ++stats_.packets;
  if (data == nullptr || size < kDataPacketBytes) {
    ++stats_.short_datagrams;
    return DecodeStatus::ShortDatagram;
  }
  if (size > kDataPacketBytes) {
    ++stats_.long_datagrams;
    return DecodeStatus::LongDatagram;
  }

  const bool is64 = model_ == SensorModel::Hdl64e;
  const bool s2_pairing = le16(data) == kUpperBlockId && le16(data + kBlockBytes) == kLowerBlockId;
  bool gps_trailer = !is64;
  if (is64) {
    gps_trailer = cfg_.hdl64_trailer == Hdl64Trailer::GpsStatus ||
                  (cfg_.hdl64_trailer == Hdl64Trailer::Auto && s2_pairing);
  }
  ReturnMode mode = ReturnMode::Strongest;
  if (is64) {
    if (gps_trailer) (void)apply_status_byte(data[1204], data[1205], unit_status_);
    switch (cfg_.hdl64_return_mode) {
      case Hdl64ReturnMode::Strongest: mode = ReturnMode::Strongest; break;
      case Hdl64ReturnMode::Last: mode = ReturnMode::Last; break;
      case Hdl64ReturnMode::Dual: mode = ReturnMode::Dual; break;
      case Hdl64ReturnMode::Auto:
        if (!gps_trailer) break;  // the original HDL-64E has one return only
        if (unit_status_.return_mode_known) {
          mode = unit_status_.return_mode;
        } else {
          // Until the status cycle has named the mode (once per 4160 packets): in dual mode
          // the four blocks of a firing share one azimuth, in single mode upper/lower pairs
          // 48 us apart never do while the unit turns.
          ++stats_.hdl64_mode_from_layout;
          const bool dual_layout = s2_pairing && le16(data + 2 * kBlockBytes) == kUpperBlockId &&
                                   le16(data + 3 * kBlockBytes) == kLowerBlockId &&
                                   le16(data + 2) == le16(data + 2 * kBlockBytes + 2);
          mode = dual_layout ? ReturnMode::Dual : ReturnMode::Strongest;
        }
        break;
    }
  } else if (data[1204] == kFactoryLast) {
    mode = ReturnMode::Last;
  } else if (data[1204] == kFactoryDual) {
    mode = ReturnMode::Dual;
  }
  last_return_mode_ = mode;
  const bool dual = mode == ReturnMode::Dual;
  out.dual_return = dual;

  // Block timing: how many blocks share one firing, how long a firing lasts, and the laser
  // schedule inside it.
  std::int64_t firing_ns = 0;
  std::size_t blocks_per_firing = dual ? 2 : 1;
  Schedule schedule = kModelSchedule;
  switch (model_) {
    case SensorModel::Hdl32e: firing_ns = kHdl32BlockNs; break;
    case SensorModel::Vlp16: firing_ns = kVlp16BlockNs; break;
    default:
      if (dual) {
        firing_ns = kHdl64DualFiringNs;
        blocks_per_firing = 4;  // upper strongest, lower strongest, upper last, lower last
        schedule = kHdl64Dual;
      } else if (s2_pairing) {
        firing_ns = kHdl64PairNs;
        blocks_per_firing = 2;  // upper and lower fire together
        schedule = kHdl64Single;
      } else {
        firing_ns = kHdl64LegacyBlockNs;
        blocks_per_firing = 1;
      }
      break;
  }
  const auto firings = static_cast<std::int64_t>(kBlocksPerPacket / blocks_per_firing);

  std::int64_t stamp = arrival_ns;
  if (gps_trailer) {
    const std::uint32_t us = le32(data + 1200);
    if (us < kUsPerHour) {
      stamp = clock_.to_ns(us);
      // HDL-32E / VLP-16: the time of the first firing. HDL-64E S2/S3: written when the
      // packet is complete, after its last firing.
      if (is64) stamp -= firings * firing_ns;
      last_good_stamp_ns_ = stamp;
      last_good_arrival_ns_ = arrival_ns;
      have_good_stamp_ = true;
    } else {
      ++stats_.bad_gps_time;
      // Stay on the sensor's clock: the last good stamp carried on by the arrival gap (never
      // back). Only before any good time is the packet stamped on its arrival.
      if (have_good_stamp_) {
        stamp = last_good_stamp_ns_ + std::max<std::int64_t>(arrival_ns - last_good_arrival_ns_, 0);
      }
    }
  } else {
    // No sensor clock: the datagram left after its last firing.
    stamp = arrival_ns - firings * firing_ns;
  }
  out.stamp_ns = stamp;

  // First pass: ids and azimuths (needed ahead for the VLP-16's interpolated azimuth).
  std::array<std::uint32_t, kBlocksPerPacket> az{};
  std::array<std::size_t, kBlocksPerPacket> base{};
  std::array<bool, kBlocksPerPacket> ok{};
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint8_t* blk = data + b * kBlockBytes;
    const std::uint16_t id = le16(blk);
    std::uint32_t a = le16(blk + 2);
    ok[b] = true;
    if (id == kUpperBlockId) {
      base[b] = 0;
    } else if (is64 && id == kLowerBlockId) {
      base[b] = 32;
    } else {
      ++stats_.bad_block_id;
      ok[b] = false;
    }
    if (a > kAzimuthFullTurnCdeg) {
      if (ok[b]) ++stats_.bad_azimuth;
      ok[b] = false;
      a = 0;  // never hand out an azimuth outside 0..35999, even on an invalid block
    }
    if (a == kAzimuthFullTurnCdeg) a = 0;  // DESIGN.md: 36000 is 0
    az[b] = a;
  }

  const std::size_t lasers = laser_count(model_);
  const std::int64_t* offsets = laser_offset_ns_[schedule].data();
  std::size_t valid_blocks = 0;
  out.block_count = kBlocksPerPacket;
  const std::size_t pair = dual ? 2 : 1;  // HDL-32E / VLP-16 blocks per firing
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    DecodedBlock& blk = out.blocks[b];
    blk = DecodedBlock{};
    blk.azimuth_cdeg = static_cast<std::uint16_t>(az[b]);
    blk.first_point = static_cast<std::uint16_t>(out.point_count);
    if (!ok[b]) continue;
    blk.valid = true;
    ++valid_blocks;
    // return_index in dual mode: 0 the last return, 1 the strongest (or second strongest).
    // HDL-32E / VLP-16 pairs are (last, strongest); HDL-64E S3 groups of four are (upper
    // strongest, lower strongest, upper last, lower last). The strongest-return block is
    // compared with its last-return partner of the same id.
    std::size_t partner = kBlocksPerPacket;
    if (dual && is64) {
      blk.return_index = (b % 4) < 2 ? 1 : 0;
      if (blk.return_index == 1) partner = b + 2;
    } else if (dual) {
      blk.return_index = static_cast<std::uint8_t>(b & 1U);
      if (blk.return_index == 1) partner = b - 1;
    }
    if (partner < kBlocksPerPacket && !(ok[partner] && base[partner] == base[b])) {
      partner = kBlocksPerPacket;
    }
    blk.stamp_ns = stamp + static_cast<std::int64_t>(b / blocks_per_firing) * firing_ns;
    std::uint32_t az2 = az[b];
    if (model_ == SensorModel::Vlp16) {
      // Step to the next firing's block, or from the previous one for the last firing.
      std::uint32_t step = 0;
      if (b + pair < kBlocksPerPacket && ok[b + pair]) {
        step = (az[b + pair] + kAzimuthFullTurnCdeg - az[b]) % kAzimuthFullTurnCdeg;
      } else if (b >= pair && ok[b - pair]) {
        step = (az[b] + kAzimuthFullTurnCdeg - az[b - pair]) % kAzimuthFullTurnCdeg;
      }
      if (step > 1000) step = 0;  // not a neighbouring firing: no interpolation
      az2 = (az[b] + step / 2) % kAzimuthFullTurnCdeg;
    }
    if (partner < kBlocksPerPacket) {
      decode_block<true>(data + b * kBlockBytes, data + partner * kBlockBytes, base[b], lasers,
                         az[b], az2, blk.stamp_ns, offsets, blk.return_index, out, blk);
    } else {
      decode_block<false>(data + b * kBlockBytes, nullptr, base[b], lasers, az[b], az2,
                          blk.stamp_ns, offsets, blk.return_index, out, blk);
    }
  }
  stats_.points += out.point_count;
  if (valid_blocks == 0) {
    ++stats_.no_valid_block;
    return DecodeStatus::NoValidBlock;
  }
  ++stats_.decoded;
  return DecodeStatus::Ok;
}

}  // namespace terraind::hal::velodyne
