// Scan assembly: decoded packets -> one revolution of points, in storage the caller owns
// (STYLE.md habit 3: "frame ready" with a bool, drops counted).
// A revolution ends at the first BLOCK whose azimuth has wrapped past the cut angle
// (DESIGN.md "Decoded frames"); the blocks of that packet from there on start the next one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "terraind/pipeline/decoded_packet.hpp"
#include "terraind/pipeline/point.hpp"

namespace terraind {

struct ScanAssemblerConfig {
  double cut_angle_deg = 0.0;        ///< a revolution ends where the azimuth wraps past this
  std::size_t max_points = 300'000;  ///< capacity of a scan (HDL-64E: about 130,000 at 10 Hz)
  double gap_factor = 1.5;           ///< a packet step this many times the usual one is a gap
};

/// One revolution. Preallocate with make_scan(); points beyond capacity are counted, not added.
struct Scan {
  std::vector<Point> points;          ///< capacity fixed at start-up
  std::uint64_t index = 0;            ///< revolution number in stream order, from 0
  std::int64_t first_stamp_ns = 0;    ///< earliest / latest point firing time
  std::int64_t last_stamp_ns = 0;
  std::uint16_t first_azimuth_cdeg = 0;  ///< first / last block azimuth
  std::uint16_t last_azimuth_cdeg = 0;
  std::uint32_t packets = 0;          ///< packets that contributed blocks
  std::uint32_t blocks = 0;
  std::uint32_t lost_packets = 0;     ///< estimated from azimuth gaps inside this revolution
  std::uint32_t overflow_points = 0;  ///< points dropped: scan capacity reached
  bool starts_at_cut = false;         ///< began at a wrap past the cut angle
  bool ends_at_cut = false;           ///< ended at a wrap past the cut angle
  /// First and last revolutions of a stream are partial: they do not span cut to cut.
  [[nodiscard]] bool partial() const { return !(starts_at_cut && ends_at_cut); }
  [[nodiscard]] double time_span_s() const {
    if (points.empty() || last_stamp_ns < first_stamp_ns) return 0.0;
    return static_cast<double>(last_stamp_ns - first_stamp_ns) * 1e-9;
  }
  void reset();
};

struct ScanStats {
  std::uint64_t packets = 0;            ///< packets offered
  std::uint64_t empty_packets = 0;      ///< no valid block: nothing to assemble
  std::uint64_t late_or_duplicate = 0;  ///< azimuth at or behind the previous packet: dropped
  /// The azimuth went back and the stream went on from there (kResyncPackets in a row behind
  /// the last accepted packet, in order among themselves: a sensor restart, a capture that
  /// starts over): the revolution in progress ends there, partial, and the stream is followed
  /// from the new azimuth. The packets of the run before the last were counted late.
  std::uint64_t azimuth_resyncs = 0;
  std::uint64_t lost_packets = 0;       ///< estimated from azimuth gaps
  std::uint64_t azimuth_backsteps = 0;  ///< blocks slightly behind their predecessor (kept)
  std::uint64_t scans = 0;              ///< revolutions handed out (complete or partial)
  std::uint64_t overflow_points = 0;
};

class ScanAssembler {
 public:
  /// Packets in a row, in order among themselves and all behind the last accepted one, that
  /// make the assembler follow the stream from their azimuth (ScanStats::azimuth_resyncs).
  /// Eight: a packet overtaken on the way, or a few repeated, never make such a run; a sensor
  /// that restarts costs 1.6 ms (HDL-32E) to 4.4 ms of its stream.
  static constexpr std::uint32_t kResyncPackets = 8;

  explicit ScanAssembler(const ScanAssemblerConfig& cfg = {});

  /// A scan with the configured capacity (the only allocation; do it at start-up).
  [[nodiscard]] Scan make_scan() const;

  /// Adds one packet's blocks to `out`. Pass the same Scan on every call: it accumulates the
  /// current revolution. Returns true when `out` holds a finished revolution; it stays valid
  /// until the next call, which starts the next revolution in `out`.
  [[nodiscard]] bool add(const DecodedPacket& pkt, Scan& out);

  /// At the end of the stream: hands out the last (partial) revolution, if any.
  [[nodiscard]] bool flush(Scan& out);

  [[nodiscard]] const ScanStats& stats() const { return stats_; }

 private:
  void begin(Scan& out);
  void append_block(const DecodedPacket& pkt, const DecodedBlock& b, Scan& out);
  void push_point(const Point& p, Scan& out);
  void start_from_spill(Scan& out);

  ScanAssemblerConfig cfg_;
  std::uint32_t cut_cdeg_ = 0;
  ScanStats stats_;
  std::uint64_t next_index_ = 0;
  bool open_ = false;          ///< `out` holds a revolution in progress
  bool handed_out_ = false;    ///< `out` holds a finished revolution; restart on next call
  bool have_prev_packet_ = false;
  std::uint32_t prev_packet_az_ = 0;
  double step_cdeg_ = 0.0;     ///< usual azimuth step from packet to packet (running mean)
  bool have_prev_block_ = false;
  std::uint32_t prev_rel_ = 0;  ///< previous block's azimuth relative to the cut
  std::uint32_t late_run_ = 0;  ///< packets in a row behind the last accepted one, in order
  std::uint32_t late_az_ = 0;   ///< the last of them
  bool spill_at_cut_ = true;    ///< the spilled blocks start at the cut (not at a resync)
  // Blocks after a split wait here (one packet at most) for the next revolution.
  Scan spill_;
};

}  // namespace terraind
