// Live UDP source: Boost.Asio sockets, recvmsg(2) for stamps and metadata, ppoll(2) waits.
#include "terraind/hal/udp_source.hpp"
#include "../clock.hpp"

// GCC 12's -Wnull-dereference fires inside Asio's scheduler (thread_info bookkeeping that
// is only reached with a thread context); the warning is about Boost's code, not this file.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address_v4.hpp>
#include <boost/asio/ip/udp.hpp>
#include <boost/system/system_error.hpp>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace terraind::hal {
namespace {

namespace asio = boost::asio;
using asio::ip::udp;

[[nodiscard]] timespec to_timespec(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

/// Control-message space for SCM_TIMESTAMPNS, IP_PKTINFO and SO_RXQ_OVFL, with room to spare.
constexpr std::size_t kControlBytes = 256;

/// One control message's header and data, read with memcpy (the buffer is not trusted to
/// be aligned for the payload type). Walks the buffer by the CMSG_* rules: each message is
/// a cmsghdr followed by its data, padded to the alignment of size_t.
struct ControlReader {
  const std::uint8_t* buf;
  std::size_t len;
  std::size_t off = 0;

  static constexpr std::size_t align(std::size_t n) {
    return (n + sizeof(std::size_t) - 1) & ~(sizeof(std::size_t) - 1);
  }
  /// Next message: fills level, type, data pointer and size; false at the end.
  bool next(int& level, int& type, const std::uint8_t*& data, std::size_t& size) {
    if (off + sizeof(cmsghdr) > len) return false;
    cmsghdr h{};
    std::memcpy(&h, buf + off, sizeof h);
    const std::size_t hdr = align(sizeof(cmsghdr));
    if (h.cmsg_len < hdr || off + h.cmsg_len > len) return false;
    level = h.cmsg_level;
    type = h.cmsg_type;
    data = buf + off + hdr;
    size = h.cmsg_len - hdr;
    off += align(h.cmsg_len);
    return true;
  }
};

struct Port {
  udp::socket socket;
  std::uint16_t port = 0;
  bool kernel_stamps = false;
  std::uint32_t last_ovfl = 0;    ///< SO_RXQ_OVFL is a running total per socket
  bool pending = false;           ///< `slot` holds a received datagram not yet handed out
  std::int64_t taken_mono_ns = 0; ///< CLOCK_MONOTONIC when `slot` was received (reorder hold)
  Datagram slot;
  explicit Port(asio::io_context& io) : socket(io) {}
};

}  // namespace

struct UdpSource::Impl {
  asio::io_context io;
  std::array<std::unique_ptr<Port>, 2> ports;
  std::size_t nports = 0;
  bool filter_source = false;
  bool monotonic = false;
  std::int64_t hold_ns = 0;     // reorder hold, 0 with one port
  std::uint32_t source_ip = 0;  // host order
  int rcvbuf = 0;
  SourceStats stats;
  UdpCounters udp;
  std::string error;

  void open(std::size_t i, const std::string& what, const UdpSourceConfig& c, std::uint16_t port,
            const asio::ip::address_v4& bind) {
    auto p = std::make_unique<Port>(io);
    const std::string where = what + " socket " + bind.to_string() + ":" + std::to_string(port);
    try {
      p->socket.open(udp::v4());
      if (c.reuse_address) p->socket.set_option(asio::socket_base::reuse_address(true));
      p->socket.bind(udp::endpoint(bind, port));
      p->socket.non_blocking(true);
    } catch (const boost::system::system_error& e) {
      throw std::runtime_error("udp source: cannot bind " + where + ": " + e.code().message());
    }
    const int fd = p->socket.native_handle();
    // SO_RCVBUFFORCE passes net.core.rmem_max with CAP_NET_ADMIN; otherwise SO_RCVBUF is
    // capped there. The granted size is read back and reported, never assumed.
    const int want = c.rcvbuf_bytes;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &want, sizeof want) != 0) {
      if (setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &want, sizeof want) != 0) {
        throw std::runtime_error("udp source: SO_RCVBUF on " + where + ": " + std::strerror(errno));
      }
    }
    asio::socket_base::receive_buffer_size granted;
    p->socket.get_option(granted);
    rcvbuf = (i == 0 || granted.value() < rcvbuf) ? granted.value() : rcvbuf;
    const int one = 1;
    p->kernel_stamps =
        c.kernel_timestamps && setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) == 0;
    if (setsockopt(fd, IPPROTO_IP, IP_PKTINFO, &one, sizeof one) != 0) {
      throw std::runtime_error("udp source: IP_PKTINFO on " + where + ": " + std::strerror(errno));
    }
    // Optional: the kernel's count of datagrams dropped for a full buffer.
    (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
    p->port = p->socket.local_endpoint().port();
    ports[i] = std::move(p);
  }

  enum class Rx { Got, Empty, Fatal };

  /// Receives datagrams from one socket until one is accepted into its slot or the socket
  /// is empty. Filtered and oversized ones are counted and skipped; after kMaxSkipped of
  /// them in a row it returns so that a flood from another sender cannot hold the caller
  /// past its timeout.
  Rx fill(Port& p) {
    constexpr int kMaxSkipped = 256;
    for (int skipped = 0; skipped < kMaxSkipped; ++skipped) {
      sockaddr_in from{};
      iovec iov{p.slot.bytes.data(), p.slot.bytes.size()};
      alignas(cmsghdr) std::array<std::uint8_t, kControlBytes> control{};
      msghdr msg{};
      msg.msg_name = &from;
      msg.msg_namelen = sizeof from;
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control.data();
      msg.msg_controllen = control.size();
      const ssize_t n = recvmsg(p.socket.native_handle(), &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return Rx::Empty;
        if (errno == EINTR) continue;
        if (errno == ENOBUFS || errno == ENOMEM || errno == ECONNREFUSED) {
          ++udp.receive_errors;
          continue;
        }
        error = std::string("udp source: recvmsg on port ") + std::to_string(p.port) + ": " +
                std::strerror(errno);
        return Rx::Fatal;
      }
      // Right after the receive, for datagrams without a kernel stamp.
      const std::int64_t user_ns = clock_ns(CLOCK_REALTIME);
      const std::int64_t mono_ns = monotonic ? clock_ns(CLOCK_MONOTONIC) : 0;
      std::int64_t kernel_ns = -1;
      std::uint32_t dst_ip = 0;
      ControlReader cr{control.data(), static_cast<std::size_t>(msg.msg_controllen)};
      int level = 0, type = 0;
      const std::uint8_t* data = nullptr;
      std::size_t size = 0;
      while (cr.next(level, type, data, size)) {
        if (level == SOL_SOCKET && type == SCM_TIMESTAMPNS && size >= sizeof(timespec)) {
          timespec ts{};
          std::memcpy(&ts, data, sizeof ts);
          kernel_ns = static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
        } else if (level == IPPROTO_IP && type == IP_PKTINFO && size >= sizeof(in_pktinfo)) {
          in_pktinfo pi{};
          std::memcpy(&pi, data, sizeof pi);
          dst_ip = ntohl(pi.ipi_addr.s_addr);
        } else if (level == SOL_SOCKET && type == SO_RXQ_OVFL && size >= sizeof(std::uint32_t)) {
          std::uint32_t total = 0;
          std::memcpy(&total, data, sizeof total);
          // A running total per socket (wraps at 2^32): add what is new since last time.
          udp.kernel_drops += static_cast<std::uint32_t>(total - p.last_ovfl);
          p.last_ovfl = total;
        }
      }
      if ((msg.msg_flags & MSG_TRUNC) != 0) {
        ++stats.oversized;
        continue;
      }
      const std::uint32_t src_ip = ntohl(from.sin_addr.s_addr);
      if (filter_source && src_ip != source_ip) {
        ++stats.filtered;
        continue;
      }
      Datagram& d = p.slot;
      d.size = static_cast<std::size_t>(n);
      if (kernel_ns >= 0) {
        d.arrival_ns = kernel_ns;
        ++udp.kernel_stamped;
      } else {
        d.arrival_ns = user_ns;
        ++udp.user_stamped;
      }
      // Realtime -> monotonic by the offset between the two clocks read just now.
      if (monotonic) d.arrival_ns -= user_ns - mono_ns;
      d.src_ip = src_ip;
      d.src_port = ntohs(from.sin_port);
      d.dst_ip = dst_ip;
      d.dst_port = p.port;
      p.taken_mono_ns = hold_ns > 0 ? clock_ns(CLOCK_MONOTONIC) : 0;
      p.pending = true;
      return Rx::Got;
    }
    return Rx::Empty;
  }
};

UdpSource::UdpSource(const UdpSourceConfig& config) : impl_(std::make_unique<Impl>()) {
  boost::system::error_code ec;
  const auto bind = asio::ip::make_address_v4(config.bind_address, ec);
  if (ec) {
    throw std::runtime_error("udp source: bind address '" + config.bind_address +
                             "' is not an IPv4 address");
  }
  if (!config.source_address.empty()) {
    const auto src = asio::ip::make_address_v4(config.source_address, ec);
    if (ec) {
      throw std::runtime_error("udp source: source address '" + config.source_address +
                               "' is not an IPv4 address");
    }
    impl_->filter_source = true;
    impl_->source_ip = src.to_uint();
  }
  impl_->monotonic = config.monotonic_stamps;
  if (config.reorder_hold_ns < 0) {
    throw std::runtime_error("udp source: reorder_hold_ns must not be negative, got " +
                             std::to_string(config.reorder_hold_ns));
  }
  if (config.rcvbuf_bytes <= 0) {
    throw std::runtime_error("udp source: rcvbuf_bytes must be positive, got " +
                             std::to_string(config.rcvbuf_bytes));
  }
  impl_->open(0, "data", config, config.data_port, bind);
  impl_->nports = 1;
  if (config.with_position) {
    if (config.position_port != 0 && config.position_port == config.data_port) {
      throw std::runtime_error("udp source: position port equals data port " +
                               std::to_string(config.data_port));
    }
    impl_->open(1, "position", config, config.position_port, bind);
    impl_->nports = 2;
    impl_->hold_ns = config.reorder_hold_ns;
  }
}

UdpSource::~UdpSource() = default;

ReadStatus UdpSource::next(Datagram& out, std::int64_t timeout_ns) {
  Impl& m = *impl_;
  const std::int64_t deadline = clock_ns(CLOCK_MONOTONIC) + (timeout_ns > 0 ? timeout_ns : 0);
  const clockid_t stamp_clock = m.monotonic ? CLOCK_MONOTONIC : CLOCK_REALTIME;
  for (;;) {
    // Look at the head of every socket, then hand out the earliest: with both ports open,
    // datagrams leave in arrival order, as a capture of the wire would hold them.
    Port* best = nullptr;
    std::size_t heads = 0;
    for (std::size_t i = 0; i < m.nports; ++i) {
      Port& p = *m.ports[i];
      if (!p.pending && m.fill(p) == Impl::Rx::Fatal) return ReadStatus::Error;
      if (!p.pending) continue;
      ++heads;
      if (best == nullptr || p.slot.arrival_ns < best->slot.arrival_ns) best = &p;
    }
    // A head alone may still have an earlier datagram on its way to the other socket: it
    // leaves once its stamp is reorder_hold_ns old, and at the latest reorder_hold_ns after
    // it was received (on the monotonic clock: a realtime clock stepped back cannot keep it).
    std::int64_t hold_left = 0;
    if (best != nullptr && heads < m.nports && m.hold_ns > 0) {
      const std::int64_t by_stamp = m.hold_ns - (clock_ns(stamp_clock) - best->slot.arrival_ns);
      const std::int64_t by_receipt = best->taken_mono_ns + m.hold_ns - clock_ns(CLOCK_MONOTONIC);
      hold_left = std::min(by_stamp, by_receipt);
    }
    if (best != nullptr && hold_left <= 0) {
      const Datagram& s = best->slot;
      std::memcpy(out.bytes.data(), s.bytes.data(), s.size);
      out.size = s.size;
      out.arrival_ns = s.arrival_ns;
      out.src_ip = s.src_ip;
      out.dst_ip = s.dst_ip;
      out.src_port = s.src_port;
      out.dst_port = s.dst_port;
      best->pending = false;
      ++m.stats.datagrams;
      return ReadStatus::Ok;
    }
    std::int64_t left = deadline - clock_ns(CLOCK_MONOTONIC);
    if (left <= 0) return ReadStatus::Timeout;
    if (best != nullptr && hold_left < left) left = hold_left;
    // Wait on the sockets without a head only: one whose head is already taken would wake
    // the wait at once.
    std::array<pollfd, 2> fds{};
    nfds_t nfds = 0;
    for (std::size_t i = 0; i < m.nports; ++i) {
      if (m.ports[i]->pending) continue;
      fds[nfds].fd = m.ports[i]->socket.native_handle();
      fds[nfds].events = POLLIN;
      ++nfds;
    }
    const timespec ts = to_timespec(left);
    const int r = ppoll(fds.data(), nfds, &ts, nullptr);
    if (r < 0 && errno != EINTR) {
      m.error = std::string("udp source: ppoll: ") + std::strerror(errno);
      return ReadStatus::Error;
    }
    if (r < 0) return ReadStatus::Timeout;  // a signal: let the caller look at its flags
  }
}

const SourceStats& UdpSource::stats() const { return impl_->stats; }
std::string UdpSource::error() const { return impl_->error; }
const UdpCounters& UdpSource::udp_counters() const { return impl_->udp; }
std::uint16_t UdpSource::data_port() const { return impl_->ports[0]->port; }
std::uint16_t UdpSource::position_port() const {
  return impl_->nports > 1 ? impl_->ports[1]->port : 0;
}
int UdpSource::granted_rcvbuf_bytes() const { return impl_->rcvbuf; }
ArrivalClock UdpSource::arrival_clock() const {
  for (std::size_t i = 0; i < impl_->nports; ++i) {
    if (!impl_->ports[i]->kernel_stamps) return ArrivalClock::UserRealtime;
  }
  return ArrivalClock::KernelRealtime;
}

}  // namespace terraind::hal
