// Where sensor datagrams come from: live UDP, pcap/pcapng replay, ... (STYLE.md habit 1).
// Plain types only: no Asio, no libpcap in this header.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace terraind::hal {

/// Largest UDP payload a source hands out; longer datagrams are dropped and counted.
inline constexpr std::size_t kMaxDatagramBytes = 1600;

/// One UDP datagram, copied into storage the caller owns.
struct Datagram {
  std::array<std::uint8_t, kMaxDatagramBytes> bytes{};
  std::size_t size = 0;
  std::int64_t arrival_ns = 0;   ///< host receive time (live) or capture time (replay), ns
  std::uint32_t src_ip = 0;      ///< IPv4, host byte order
  std::uint32_t dst_ip = 0;
  std::uint16_t src_port = 0;
  std::uint16_t dst_port = 0;
};

enum class ReadStatus {
  Ok,        ///< `out` holds a datagram
  Timeout,   ///< nothing arrived within the wait (live sources)
  End,       ///< the recording is exhausted (replay sources)
  Error,     ///< unrecoverable; see error()
};

/// Counters every source keeps; nothing is dropped without being counted here.
struct SourceStats {
  std::uint64_t datagrams = 0;         ///< handed out
  std::uint64_t filtered = 0;          ///< skipped by port / address filter (not an error)
  std::uint64_t non_udp = 0;           ///< frames that are not IPv4/UDP (replay)
  std::uint64_t oversized = 0;         ///< longer than kMaxDatagramBytes
  std::uint64_t malformed = 0;         ///< bad link/IP/UDP headers
  std::uint64_t truncated_records = 0; ///< capture records cut short (replay)
  std::uint64_t snapped_records = 0;   ///< records captured shorter than sent (snaplen, replay)
  std::uint64_t ip_fragments = 0;      ///< IPv4 fragments (not reassembled; replay)
  std::uint64_t ip_length_mismatch = 0;  ///< kept: IPv4 length beyond frame, UDP length fits
};

class PacketSource {
 public:
  virtual ~PacketSource() = default;
  /// Fetches the next datagram into `out`, waiting at most `timeout_ns` (live sources).
  [[nodiscard]] virtual ReadStatus next(Datagram& out, std::int64_t timeout_ns) = 0;
  [[nodiscard]] virtual const SourceStats& stats() const = 0;
  [[nodiscard]] virtual std::string error() const = 0;
};

}  // namespace terraind::hal
