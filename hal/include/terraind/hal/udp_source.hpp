// Live Velodyne datagrams over UDP (data port 2368, optionally position port 8308).
//
// Boost.Asio owns the sockets (open, bind, options); the receive path reads with
// recvmsg(2) on the native handle so that the kernel's arrival stamp (SO_TIMESTAMPNS), the
// datagram's destination address (IP_PKTINFO), truncation (MSG_TRUNC) and the socket's own
// drop counter (SO_RXQ_OVFL) come with each datagram. Waiting is ppoll(2) on the sockets:
// the thread sleeps until a datagram or the timeout, it never spins.
// Asio stays out of this header (private implementation), so callers see plain types.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "terraind/hal/packet_source.hpp"

namespace terraind::hal {

struct UdpSourceConfig {
  std::string bind_address = "0.0.0.0";  ///< IPv4 to bind; 0.0.0.0 also receives broadcasts
  std::uint16_t data_port = 2368;        ///< 0 = an ephemeral port (tests); see data_port()
  bool with_position = false;            ///< also listen on position_port
  std::uint16_t position_port = 8308;    ///< 0 = ephemeral
  std::string source_address;            ///< accept only datagrams from this IPv4; empty = any
  int rcvbuf_bytes = 8 * 1024 * 1024;    ///< SO_RCVBUF request (a sensor burst is ~1.4 MB/s)
  bool kernel_timestamps = true;         ///< ask for SO_TIMESTAMPNS
  /// Stamps on CLOCK_MONOTONIC instead of CLOCK_REALTIME, for deadlines measured against the
  /// monotonic clock. A kernel (realtime) stamp is moved by the realtime-monotonic offset read
  /// right after the receive, so it keeps the kernel's precision.
  bool monotonic_stamps = false;
  bool reuse_address = false;            ///< SO_REUSEADDR, to share a broadcast port
  /// With both ports open: how long a datagram whose arrival stamp is younger than this
  /// waits for the other socket before it is handed out alone. The kernel may deliver a
  /// datagram to one socket after a later one reached the other (per-CPU backlogs on
  /// loopback, receive queues hashed by port on a NIC), stamped in the order they came in;
  /// the hold puts them back in stamp order. 0 = hand out at once. Adds at most this to
  /// the latency of a datagram that arrives alone; ignored with one port.
  std::int64_t reorder_hold_ns = 200'000;
};

/// Which clock stamped a datagram. Both are CLOCK_REALTIME (ns since the Unix epoch), so
/// stamps compare with capture files and with the sensor's GPS time (unless
/// monotonic_stamps moves them to CLOCK_MONOTONIC); the kernel stamp is taken when the
/// datagram reaches the socket, the user-space one right after recvmsg returns (later by
/// the time the datagram waited in the socket buffer).
enum class ArrivalClock : std::uint8_t { KernelRealtime, UserRealtime };

/// Counters beyond SourceStats that only a live socket has.
struct UdpCounters {
  std::uint64_t kernel_drops = 0;     ///< datagrams the kernel dropped (socket buffer full),
                                      ///< from SO_RXQ_OVFL; 0 where the kernel lacks it
  std::uint64_t receive_errors = 0;   ///< transient recvmsg errors (ENOBUFS, ...)
  std::uint64_t kernel_stamped = 0;   ///< datagrams with an SO_TIMESTAMPNS stamp
  std::uint64_t user_stamped = 0;     ///< datagrams stamped with clock_gettime instead
};

class UdpSource final : public PacketSource {
 public:
  /// Opens and binds the sockets; throws std::runtime_error naming the address, port and
  /// reason (start-up error tier, STYLE.md habit 5).
  explicit UdpSource(const UdpSourceConfig& config);
  ~UdpSource() override;
  UdpSource(const UdpSource&) = delete;
  UdpSource& operator=(const UdpSource&) = delete;

  /// Next datagram from either port, in order of arrival stamps; waits at most
  /// `timeout_ns` (0: only what is already queued and, with both ports, older than
  /// reorder_hold_ns). Datagrams from another source address
  /// are counted as filtered, longer than kMaxDatagramBytes as oversized; neither is
  /// returned. No allocation.
  [[nodiscard]] ReadStatus next(Datagram& out, std::int64_t timeout_ns) override;
  [[nodiscard]] const SourceStats& stats() const override;
  [[nodiscard]] std::string error() const override;

  [[nodiscard]] const UdpCounters& udp_counters() const;
  /// The ports actually bound (the ephemeral ones included); position 0 when off.
  [[nodiscard]] std::uint16_t data_port() const;
  [[nodiscard]] std::uint16_t position_port() const;
  /// Receive buffer as the kernel reports it (Linux doubles the request for bookkeeping
  /// and caps it at net.core.rmem_max unless CAP_NET_ADMIN allows SO_RCVBUFFORCE).
  [[nodiscard]] int granted_rcvbuf_bytes() const;
  /// The buffer granted in the units of the request (`UdpConfig::rcvbuf_bytes`): half what
  /// the kernel reports. Less than the request means net.core.rmem_max capped it.
  [[nodiscard]] int usable_rcvbuf_bytes() const { return granted_rcvbuf_bytes() / 2; }
  /// KernelRealtime when SO_TIMESTAMPNS was accepted on every socket.
  [[nodiscard]] ArrivalClock arrival_clock() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraind::hal
