// libFuzzer target: scan assembly behind the real Velodyne decoder, on packet streams the
// input describes (each record builds one well-formed data packet: start azimuth, step,
// block ids, missing echoes, dual-return pairs, time), interleaved with end-of-stream flushes.
// It checks what the stages after it rely on: revolutions numbered in order, none without
// a block, none over capacity, the cut flags where the revolution really began and ended
// (a resync, when the azimuth goes back, ends one and begins the next away from the cut), and
// every point and block of an accepted packet either in a revolution or counted.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "fuzz_util.hpp"
#include "fuzz_velodyne.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/pipeline/scan_assembler.hpp"

namespace vd = terraind::hal::velodyne;
using terraind::fuzz::check;

namespace {

constexpr std::size_t kHeaderBytes = 4;  // model, capacity, cut angle (2)
constexpr std::size_t kRecordBytes = 8;

struct Decoders {
  std::unique_ptr<vd::PacketDecoder> d32, d16, d64;
  Decoders()
      : d32(std::make_unique<vd::PacketDecoder>(vd::SensorModel::Hdl32e,
                                                vd::default_calibration(vd::SensorModel::Hdl32e))),
        d16(std::make_unique<vd::PacketDecoder>(vd::SensorModel::Vlp16,
                                                vd::default_calibration(vd::SensorModel::Vlp16))),
        d64(std::make_unique<vd::PacketDecoder>(vd::SensorModel::Hdl64e, terraind::fuzz::hdl64e_calibration())) {}
};

/// What the stream has handed out, summed, to compare with the assembler's own counters.
struct Tally {
  std::uint64_t next_index = 0;
  std::uint64_t scans = 0;
  std::uint64_t points_in = 0, points_out = 0, overflow = 0;
  std::uint64_t blocks_in = 0, blocks_out = 0;
  std::uint64_t lost = 0;
  bool fresh = true;  ///< the next revolution is the first of a stream (or after a flush)
};

/// `at_cut`: the revolution must end at the cut (not handed out by a flush or a resync).
void check_scan(const terraind::Scan& s, std::size_t capacity, bool at_cut, Tally& t) {
  check(s.index == t.next_index);
  ++t.next_index;
  ++t.scans;
  check(s.blocks >= 1);
  check(s.packets >= 1 && s.packets <= s.blocks);
  check(s.points.size() <= capacity);
  check(s.first_azimuth_cdeg < 36000 && s.last_azimuth_cdeg < 36000);
  // Only the first revolution of a stream, or the one after a resync, begins anywhere; only
  // the last, or the one a resync cut short, ends anywhere.
  check(s.starts_at_cut == !t.fresh);
  check(s.ends_at_cut == at_cut);
  check(s.partial() == (t.fresh || !at_cut));
  if (!s.points.empty()) {
    check(s.first_stamp_ns <= s.last_stamp_ns);
    for (const auto& p : s.points) check(p.stamp_ns >= s.first_stamp_ns && p.stamp_ns <= s.last_stamp_ns);
  }
  check(s.time_span_s() >= 0.0);
  t.points_out += s.points.size();
  t.overflow += s.overflow_points;
  t.blocks_out += s.blocks;
  t.lost += s.lost_packets;
  t.fresh = !at_cut;
}

/// One data packet from an 8-byte record: [flags, azimuth lo, azimuth hi, step, missing-echo
/// mask, distance, time step, intensity]. The azimuth's top bit makes it relative: the last
/// packet's plus 4 x its low byte, so that runs of packets in order (after a jump back, a
/// resync) come easily.
void build_packet(vd::SensorModel model, const std::uint8_t* r, std::uint32_t& clock_us,
                  std::uint32_t& last_az0, std::array<std::uint8_t, vd::kDataPacketBytes>& pkt) {
  pkt.fill(0);
  const std::uint8_t flags = r[0];
  const bool dual = (flags & 0x04) != 0;
  const std::uint32_t az0 = (r[2] & 0x80) != 0 ? (last_az0 + 4u * r[1]) % 36000u
                                               : static_cast<std::uint32_t>(r[1] | (r[2] << 8));  // up to 32767
  last_az0 = az0;
  const std::uint32_t step = r[3];
  for (std::size_t b = 0; b < 12; ++b) {
    std::uint8_t* blk = pkt.data() + b * 100;
    blk[0] = 0xFF;
    std::size_t firing = b;
    if (model == vd::SensorModel::Hdl64e) {
      blk[1] = (b % 2 == 0) ? 0xEE : 0xDD;  // upper / lower lasers at one azimuth
      firing = dual ? b / 4 : b / 2;         // dual: [U, L] strongest then [U, L] last
    } else {
      blk[1] = 0xEE;
      if (dual) firing = b / 2;  // last and strongest return at one azimuth
    }
    if ((flags & 0x08) != 0 && b == ((flags >> 4) % 12)) blk[1] = 0x11;  // a bad block id
    std::uint32_t az = az0 + static_cast<std::uint32_t>(firing) * step;
    // A raw azimuth above 36000 on purpose (flag 0x80, first record byte high) or folded.
    if ((flags & 0x80) == 0 || b != 11) az %= 36000;
    blk[2] = static_cast<std::uint8_t>(az & 0xFF);
    blk[3] = static_cast<std::uint8_t>((az >> 8) & 0xFF);
    for (std::size_t k = 0; k < 32; ++k) {
      std::uint8_t* rec = blk + 4 + k * 3;
      const bool missing = ((r[4] >> (k % 8)) & 1) != 0;
      const std::uint32_t dist = missing ? 0 : 500u + r[5] * 20u + static_cast<std::uint32_t>(k);
      rec[0] = static_cast<std::uint8_t>(dist & 0xFF);
      rec[1] = static_cast<std::uint8_t>(dist >> 8);
      rec[2] = static_cast<std::uint8_t>(r[7] + k);
    }
  }
  clock_us = (clock_us + 50u * r[6]) % 3'600'000'000u;
  pkt[1200] = static_cast<std::uint8_t>(clock_us & 0xFF);
  pkt[1201] = static_cast<std::uint8_t>((clock_us >> 8) & 0xFF);
  pkt[1202] = static_cast<std::uint8_t>((clock_us >> 16) & 0xFF);
  pkt[1203] = static_cast<std::uint8_t>((clock_us >> 24) & 0xFF);
  if (model == vd::SensorModel::Hdl64e) {
    pkt[1204] = 0xF9;  // status "multiple return mode"
    pkt[1205] = dual ? 2 : 0;
  } else {
    pkt[1204] = dual ? 0x39 : 0x37;
    pkt[1205] = model == vd::SensorModel::Vlp16 ? 0x22 : 0x21;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Decoders dec;
  static auto pkt_out = std::make_unique<terraind::DecodedPacket>();
  if (size < kHeaderBytes) return 0;
  const vd::SensorModel models[] = {vd::SensorModel::Hdl32e, vd::SensorModel::Vlp16,
                                    vd::SensorModel::Hdl64e};
  const vd::SensorModel model = models[data[0] % 3];
  vd::PacketDecoder& d = model == vd::SensorModel::Hdl32e ? *dec.d32
                         : model == vd::SensorModel::Vlp16 ? *dec.d16
                                                           : *dec.d64;
  terraind::ScanAssemblerConfig cfg;
  cfg.max_points = 100u + 200u * data[1];  // small enough to overflow within a few packets
  cfg.cut_angle_deg = static_cast<double>(data[2] | (data[3] << 8)) / 100.0 - 100.0;
  terraind::ScanAssembler a(cfg);
  terraind::Scan scan = a.make_scan();
  const std::size_t capacity = scan.points.capacity();
  check(capacity >= cfg.max_points);

  Tally t;
  std::uint32_t clock_us = 0, last_az0 = 0;
  std::array<std::uint8_t, vd::kDataPacketBytes> pkt{};
  std::uint64_t offered = 0;
  for (std::size_t off = kHeaderBytes; off + kRecordBytes <= size; off += kRecordBytes) {
    const std::uint8_t* r = data + off;
    if ((r[0] & 0x03) == 0x03) {  // end of stream
      if (a.flush(scan)) check_scan(scan, capacity, false, t);
      t.fresh = true;
      continue;
    }
    build_packet(model, r, clock_us, last_az0, pkt);
    const auto st = d.decode(pkt.data(), pkt.size(), 1'000'000'000, *pkt_out);
    if (st != vd::DecodeStatus::Ok) check(pkt_out->point_count == 0);
    std::uint64_t valid_blocks = 0, valid_points = 0;
    for (std::size_t b = 0; b < pkt_out->block_count; ++b) {
      const auto& blk = pkt_out->blocks[b];
      if (!blk.valid) continue;
      ++valid_blocks;
      valid_points += blk.point_count;
    }
    const terraind::ScanStats before = a.stats();
    const bool done = a.add(*pkt_out, scan);
    ++offered;
    const terraind::ScanStats& after = a.stats();
    check(after.packets == offered);
    const bool dropped = after.empty_packets != before.empty_packets ||
                         after.late_or_duplicate != before.late_or_duplicate;
    const bool resync = after.azimuth_resyncs != before.azimuth_resyncs;
    check(!(resync && dropped));
    check(after.azimuth_resyncs <= before.azimuth_resyncs + 1);
    check(dropped || valid_blocks > 0);
    if (!dropped) {
      t.blocks_in += valid_blocks;
      t.points_in += valid_points;
    }
    if (done) check_scan(scan, capacity, !resync, t);
  }
  if (a.flush(scan)) check_scan(scan, capacity, false, t);

  // Nothing lost silently: every accepted block and point is in a revolution or counted.
  const terraind::ScanStats& s = a.stats();
  check(s.scans == t.scans);
  check(t.blocks_out == t.blocks_in);
  check(t.points_out + t.overflow == t.points_in);
  check(s.overflow_points == t.overflow);
  check(s.lost_packets == t.lost);
  return 0;
}
