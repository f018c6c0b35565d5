// libFuzzer target: Velodyne packet decoder and sensor recognition on arbitrary bytes.
// Each input is decoded as it is (any length) and also laid over a well-formed packet, so
// that mutations reach block, azimuth and trailer handling at once.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "fuzz_velodyne.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/hal/velodyne/sensor_detect.hpp"
#include "terraind/hal/velodyne/unit_status.hpp"

namespace vd = terraind::hal::velodyne;

namespace {
struct Decoders {
  vd::Calibration cal64 = terraind::fuzz::hdl64e_calibration();
  std::unique_ptr<vd::PacketDecoder> d64, d64dual, d32, d16;
  std::unique_ptr<terraind::DecodedPacket> out = std::make_unique<terraind::DecodedPacket>();
  Decoders() {
    d64 = std::make_unique<vd::PacketDecoder>(vd::SensorModel::Hdl64e, cal64);
    vd::DecoderConfig dual;
    dual.hdl64_return_mode = vd::Hdl64ReturnMode::Dual;
    d64dual = std::make_unique<vd::PacketDecoder>(vd::SensorModel::Hdl64e, cal64, dual);
    d32 = std::make_unique<vd::PacketDecoder>(vd::SensorModel::Hdl32e,
                                              vd::default_calibration(vd::SensorModel::Hdl32e));
    d16 = std::make_unique<vd::PacketDecoder>(vd::SensorModel::Vlp16,
                                              vd::default_calibration(vd::SensorModel::Vlp16));
  }
  void all(const std::uint8_t* p, std::size_t n) {
    for (auto* d : {d64.get(), d64dual.get(), d32.get(), d16.get()}) {
      (void)d->decode(p, n, 1'000'000'000, *out);
      // Invariants a consumer relies on.
      if (out->point_count > terraind::kMaxPointsPerPacket) __builtin_trap();
      for (std::size_t b = 0; b < out->block_count; ++b) {
        const auto& blk = out->blocks[b];
        if (blk.azimuth_cdeg >= 36000) __builtin_trap();
        if (blk.first_point + blk.point_count > out->point_count) __builtin_trap();
      }
      for (std::size_t i = 0; i < out->point_count; ++i) {
        const auto& pt = out->points[i];
        if (pt.azimuth_cdeg >= 36000 || !(pt.intensity >= 0.0F && pt.intensity <= 255.0F)) {
          __builtin_trap();
        }
      }
    }
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Decoders d;
  d.all(data, size);
  std::array<std::uint8_t, vd::kDataPacketBytes> pkt{};
  for (std::size_t b = 0; b < 12; ++b) {
    pkt[b * 100] = 0xFF;
    pkt[b * 100 + 1] = (b % 2 == 1 && size > 0 && (data[0] & 1)) ? 0xDD : 0xEE;
    pkt[b * 100 + 2] = static_cast<std::uint8_t>(b * 20);
  }
  pkt[1204] = 0x37;
  pkt[1205] = 0x21;
  std::memcpy(pkt.data() + (size > 0 ? data[0] % 8 : 0), data,
              std::min(size, pkt.size() - 8));
  d.all(pkt.data(), pkt.size());
  // HDL-64E S3 dual layout (groups of four blocks at one azimuth, status "both"), so that
  // the duplicate check between blocks of a firing meets mutated records.
  for (std::size_t b = 0; b < 12; ++b) {
    pkt[b * 100] = 0xFF;
    pkt[b * 100 + 1] = (b % 2 == 0) ? 0xEE : 0xDD;
    pkt[b * 100 + 2] = static_cast<std::uint8_t>((b / 4) * 21);
    pkt[b * 100 + 3] = 0;
  }
  pkt[1204] = 0xF9;
  pkt[1205] = 2;
  d.all(pkt.data(), pkt.size());
  // The status cycle: the input as (type, value) pairs, and as a calibration stream.
  static vd::UnitStatus status;
  for (std::size_t i = 0; i + 1 < size; i += 2) (void)vd::apply_status_byte(data[i], data[i + 1], status);
  if (status.stream_pos >= vd::kStatusCalibrationBytes) __builtin_trap();
  std::array<std::uint8_t, vd::kStatusCalibrationBytes> stream{};
  std::memcpy(stream.data(), data, std::min(size, stream.size()));
  const vd::UnitCalibration u = vd::decode_unit_calibration(stream.data(), stream.size());
  if (u.crc_ok != (u.crc_stored == u.crc_computed || u.crc_stored == 1820)) __builtin_trap();
  vd::SensorDetector det;
  det.add_packet(pkt.data(), pkt.size(), 0);
  det.add_packet(data, size, 552'000);
  (void)det.result();
  return 0;
}
