#include "terraind/pipeline/scan_assembler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace terraind {

namespace {
constexpr std::uint32_t kTurn = 36000;
constexpr std::uint32_t kHalfTurn = 18000;
inline std::uint32_t forward(std::uint32_t from, std::uint32_t to) {
  return (to + kTurn - from) % kTurn;
}
}  // namespace

void Scan::reset() {
  points.clear();
  index = 0;
  first_stamp_ns = std::numeric_limits<std::int64_t>::max();
  last_stamp_ns = std::numeric_limits<std::int64_t>::min();
  first_azimuth_cdeg = last_azimuth_cdeg = 0;
  packets = blocks = lost_packets = overflow_points = 0;
  starts_at_cut = ends_at_cut = false;
}

ScanAssembler::ScanAssembler(const ScanAssemblerConfig& cfg) : cfg_(cfg) {
  double cut = std::fmod(cfg.cut_angle_deg, 360.0);
  if (cut < 0) cut += 360.0;
  cut_cdeg_ = static_cast<std::uint32_t>(std::lround(cut * 100.0)) % kTurn;
  spill_.points.reserve(kMaxPointsPerPacket);
  spill_.reset();
}

Scan ScanAssembler::make_scan() const {
  Scan s;
  s.points.reserve(cfg_.max_points);
  s.reset();
  return s;
}

void ScanAssembler::begin(Scan& out) {
  out.reset();
  out.index = next_index_++;
  open_ = true;
}

void ScanAssembler::push_point(const Point& p, Scan& out) {
  if (out.points.size() >= out.points.capacity()) {
    ++out.overflow_points;
    ++stats_.overflow_points;
    return;
  }
  out.points.push_back(p);  // within reserved capacity: no allocation
  out.first_stamp_ns = std::min(out.first_stamp_ns, p.stamp_ns);
  out.last_stamp_ns = std::max(out.last_stamp_ns, p.stamp_ns);
}

void ScanAssembler::start_from_spill(Scan& out) {
  begin(out);
  out.starts_at_cut = spill_at_cut_;
  spill_at_cut_ = true;
  if (spill_.blocks > 0) {
    out.first_azimuth_cdeg = spill_.first_azimuth_cdeg;
    out.last_azimuth_cdeg = spill_.last_azimuth_cdeg;
    out.blocks = spill_.blocks;
    out.packets = 1;
    for (const Point& p : spill_.points) push_point(p, out);
  }
  spill_.reset();
}

void ScanAssembler::append_block(const DecodedPacket& pkt, const DecodedBlock& b, Scan& out) {
  if (out.blocks == 0) out.first_azimuth_cdeg = b.azimuth_cdeg;
  out.last_azimuth_cdeg = b.azimuth_cdeg;
  ++out.blocks;
  const std::size_t end = std::min<std::size_t>(b.first_point + b.point_count, pkt.point_count);
  for (std::size_t i = b.first_point; i < end; ++i) push_point(pkt.points[i], out);
}

bool ScanAssembler::add(const DecodedPacket& pkt, Scan& out) {
  ++stats_.packets;
  if (handed_out_) {
    // The previous call finished a revolution in `out`; the blocks after its split start
    // this one.
    handed_out_ = false;
    start_from_spill(out);
  }
  if (!open_) begin(out);

  const DecodedBlock* first = nullptr;
  for (std::size_t i = 0; i < pkt.block_count && i < kMaxBlocksPerPacket; ++i) {
    if (pkt.blocks[i].valid) {
      first = &pkt.blocks[i];
      break;
    }
  }
  if (first == nullptr) {
    ++stats_.empty_packets;
    return false;
  }
  const std::uint32_t az0 = first->azimuth_cdeg % kTurn;
  bool resync = false;
  const std::uint32_t d = have_prev_packet_ ? forward(prev_packet_az_, az0) : 0;
  if (have_prev_packet_ && (d == 0 || d > kHalfTurn)) {
    // At or behind the previous packet: a duplicate or a packet overtaken on the way,
    // unless a run of them goes on in order from there: then the azimuth went back.
    const std::uint32_t dl = forward(late_az_, az0);
    late_run_ = (late_run_ > 0 && dl > 0 && dl <= kHalfTurn) ? late_run_ + 1 : 1;
    late_az_ = az0;
    if (late_run_ < kResyncPackets) {
      ++stats_.late_or_duplicate;
      return false;
    }
    resync = true;
    ++stats_.azimuth_resyncs;
    have_prev_block_ = false;  // no wrap to find against the blocks before the jump
  }
  late_run_ = 0;
  if (have_prev_packet_ && !resync) {
    if (step_cdeg_ > 0.0 && static_cast<double>(d) > cfg_.gap_factor * step_cdeg_) {
      const auto lost = static_cast<std::uint32_t>(
          std::max(0L, std::lround(static_cast<double>(d) / step_cdeg_) - 1));
      out.lost_packets += lost;
      stats_.lost_packets += lost;
    } else {
      step_cdeg_ = step_cdeg_ == 0.0 ? d : 0.9 * step_cdeg_ + 0.1 * static_cast<double>(d);
    }
  }
  have_prev_packet_ = true;
  prev_packet_az_ = az0;

  // A resync ends the revolution in progress before this packet (it did not reach the cut);
  // this packet's blocks open the next one, which does not start at the cut either.
  bool split = resync && out.blocks > 0;
  if (split) spill_at_cut_ = false;
  bool counted_packet = false;
  for (std::size_t i = 0; i < pkt.block_count && i < kMaxBlocksPerPacket; ++i) {
    const DecodedBlock& b = pkt.blocks[i];
    if (!b.valid) continue;
    const std::uint32_t rel = forward(cut_cdeg_, b.azimuth_cdeg % kTurn);
    if (have_prev_block_ && !split) {
      if (rel < prev_rel_ && prev_rel_ - rel > kHalfTurn) {
        split = true;  // wrapped past the cut: this block opens the next revolution
        out.ends_at_cut = true;
      } else if (rel < prev_rel_) {
        ++stats_.azimuth_backsteps;
      }
    }
    have_prev_block_ = true;
    prev_rel_ = rel;
    if (split) {
      if (spill_.blocks == 0) spill_.first_azimuth_cdeg = b.azimuth_cdeg;
      spill_.last_azimuth_cdeg = b.azimuth_cdeg;
      ++spill_.blocks;
      const std::size_t end = std::min<std::size_t>(b.first_point + b.point_count, pkt.point_count);
      for (std::size_t k = b.first_point; k < end; ++k) spill_.points.push_back(pkt.points[k]);
    } else {
      if (!counted_packet) {
        ++out.packets;
        counted_packet = true;
      }
      append_block(pkt, b, out);
    }
  }
  if (split) {
    handed_out_ = true;
    open_ = false;
    ++stats_.scans;
    return true;
  }
  return false;
}

bool ScanAssembler::flush(Scan& out) {
  bool have = false;
  if (handed_out_) {
    handed_out_ = false;
    have = spill_.blocks > 0;
    if (have) start_from_spill(out);
    spill_.reset();
  } else if (open_ && out.blocks > 0) {
    have = true;
  }
  if (have) {
    out.ends_at_cut = false;
    ++stats_.scans;
  }
  open_ = false;
  have_prev_packet_ = false;
  have_prev_block_ = false;
  step_cdeg_ = 0.0;
  late_run_ = 0;
  spill_at_cut_ = true;
  return have;
}

}  // namespace terraind
