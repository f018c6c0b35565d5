// Offline replay of a pcap or pcapng capture as a PacketSource (libpcap behind a private
// implementation: no libpcap type in this header). Ethernet (with up to two VLAN tags) and
// Linux cooked captures (SLL, SLL2), IPv4/UDP parsed by hand with every length checked.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "terraind/hal/packet_source.hpp"

namespace terraind::hal {

struct PcapSourceConfig {
  std::filesystem::path file;
  std::uint16_t dst_port = 0;  ///< only datagrams to this UDP port (0: every port)
  std::uint16_t also_port = 0; ///< ... and to this one (position packets; 0: none)
};

class PcapSource final : public PacketSource {
 public:
  /// Opens the capture. Throws std::runtime_error naming the file and what is wrong
  /// (missing, not a capture, empty header, unsupported link type).
  explicit PcapSource(const PcapSourceConfig& cfg);
  ~PcapSource() override;
  PcapSource(const PcapSource&) = delete;
  PcapSource& operator=(const PcapSource&) = delete;

  /// Next UDP datagram in capture order; End at the end of the file, also when the file
  /// ends in a cut-off record (counted in stats().truncated_records, told by warning()).
  /// `timeout_ns` is ignored: a file never waits.
  [[nodiscard]] ReadStatus next(Datagram& out, std::int64_t timeout_ns) override;
  [[nodiscard]] const SourceStats& stats() const override;
  [[nodiscard]] std::string error() const override;
  /// Non-fatal note about the capture, e.g. the truncated last record; empty if none.
  [[nodiscard]] std::string warning() const;
  /// libpcap link type of the capture (DLT_EN10MB = 1, DLT_LINUX_SLL = 113, SLL2 = 276).
  [[nodiscard]] int link_type() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Link-layer framing a capture may use.
enum class LinkType : std::uint8_t { Ethernet, LinuxSll, LinuxSll2 };

enum class FrameStatus : std::uint8_t { Udp, NotIpv4Udp, Fragment, Malformed };

/// Where a UDP payload lies inside one captured frame (pure parser, fuzzable on its own).
struct UdpView {
  std::size_t payload_offset = 0;
  std::size_t payload_size = 0;
  std::uint32_t src_ip = 0, dst_ip = 0;  ///< host byte order
  std::uint16_t src_port = 0, dst_port = 0;
  bool ip_length_mismatch = false;  ///< IPv4 total length beyond the frame; UDP length used
};

/// Parses link, IPv4 and UDP headers of `frame` (captured bytes).
FrameStatus parse_udp_frame(const std::uint8_t* frame, std::size_t size, LinkType link,
                            UdpView& out);

}  // namespace terraind::hal
