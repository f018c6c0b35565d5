// Writes datagrams to a classic libpcap file as Ethernet / IPv4 / UDP frames, stamped with
// their original arrival time, so a recording replays through any libpcap reader (the
// project's pcap source, tcpdump, Wireshark, VeloView) exactly as it was received.
// libpcap stays out of this header (private implementation).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "terraind/hal/packet_source.hpp"

namespace terraind::hal {

struct PcapWriterConfig {
  /// Nanosecond time stamps (pcap magic 0xa1b23c4d) instead of the classic microseconds
  /// (0xa1b2c3d4). Microseconds are what every reader understands and what Velodyne
  /// captures use; live kernel stamps then lose their last three digits.
  bool nanosecond = false;
  std::uint32_t snaplen = 65535;
};

/// Bytes of the Ethernet, IPv4 and UDP headers written before each payload.
inline constexpr std::size_t kFrameHeaderBytes = 14 + 20 + 8;

class PcapWriter {
 public:
  /// Creates (truncates) FILE; throws std::runtime_error naming the file and the reason.
  explicit PcapWriter(const std::filesystem::path& file, const PcapWriterConfig& config = {});
  ~PcapWriter();  ///< flushes and closes
  PcapWriter(const PcapWriter&) = delete;
  PcapWriter& operator=(const PcapWriter&) = delete;

  /// Appends one datagram as a frame: source and destination address and port from `d`
  /// (MAC addresses made up from the IPv4 addresses, broadcast stays broadcast), a valid
  /// IPv4 header checksum and UDP checksum, time stamp d.arrival_ns. No allocation.
  /// Returns false (see error()) when the file cannot be written.
  [[nodiscard]] bool write(const Datagram& d);
  /// Pushes buffered frames to the file; false on a write error.
  [[nodiscard]] bool flush();
  /// Flushes and closes; later writes fail. Returns false on a write error.
  [[nodiscard]] bool close();

  [[nodiscard]] std::uint64_t frames() const;
  [[nodiscard]] std::uint64_t payload_bytes() const;
  [[nodiscard]] std::string error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraind::hal
