// Local socket back-end: one UDP datagram per CAN frame to 127.0.0.1:port, where a test ECU
// (tests/tools/test_ecu.cpp) or any tool reads them. Datagram layout in can_bus.hpp and
// docs/can.md. The socket is connect()ed so a missing receiver shows up as ECONNREFUSED,
// counted as a send error, the way a CAN controller reports frames nobody acknowledged.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "terraind/hal/can_bus.hpp"
#include "../clock.hpp"
#include "can_failure.hpp"

namespace terraind::hal {

namespace {

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

sockaddr_in parse_loopback(const std::string& address) {
  const auto colon = address.rfind(':');
  if (colon == std::string::npos) {
    throw CanOpenError("can socket: address '" + address + "' is not host:port");
  }
  const std::string host = address.substr(0, colon);
  const std::string port = address.substr(colon + 1);
  if (host != "127.0.0.1" && host != "localhost") {
    throw CanOpenError("can socket: address '" + address +
                       "' must be on 127.0.0.1 (the socket back-end is for local test ECUs)");
  }
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || p <= 0 || p > 65535) {
    throw CanOpenError("can socket: port of '" + address + "' is not in 1..65535");
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(p));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

class CanSocketBus final : public CanBus {
 public:
  explicit CanSocketBus(const std::string& address) : address_(address) {
    const sockaddr_in dst = parse_loopback(address);
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw CanOpenError(std::string("can socket: socket(): ") + std::strerror(errno));
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&dst), sizeof(dst)) < 0) {
      const int e = errno;
      ::close(fd_);
      throw CanOpenError("can socket: connect to " + address + ": " + std::strerror(e));
    }
  }
  ~CanSocketBus() override {
    if (fd_ >= 0) ::close(fd_);
  }
  CanSocketBus(const CanSocketBus&) = delete;
  CanSocketBus& operator=(const CanSocketBus&) = delete;

  int send(const CanFrame& frame) override {
    if (frame.dlc > 8) {
      ++stats_.send_errors;
      fail_.set("dlc above 8");
      return -1;
    }
    CanFrame f = frame;
    if (f.stamp_ns == 0) f.stamp_ns = clock_ns(CLOCK_REALTIME);
    std::uint8_t buf[kCanDatagramBytes];
    const std::size_t n = encode_can_datagram(f, buf);
    const ssize_t w = ::send(fd_, buf, n, 0);
    if (w == static_cast<ssize_t>(n)) {
      ++stats_.sent;
      return 1;
    }
    stats_.last_errno = errno;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      ++stats_.overflows;
      return 0;
    }
    if (w < 0 && errno == ECONNREFUSED) ++stats_.no_ack;
    ++stats_.send_errors;
    if (w < 0) fail_.set("send failed", errno);
    else fail_.set("short write");
    return -1;
  }
  /// What the receiver sends back (error frames, as a controller reports them; data frames).
  int receive(CanFrame& out, std::int64_t timeout_ns) override {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(timeout_ns));
    if (r <= 0) {
      if (r < 0 && errno != EINTR) {
        stats_.last_errno = errno;
        ++stats_.receive_errors;
        return -1;
      }
      return 0;
    }
    std::uint8_t buf[64];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    if (n < 0) {
      // ECONNREFUSED: an earlier send found nobody (counted there, as no_ack)
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNREFUSED) return 0;
      stats_.last_errno = errno;
      ++stats_.receive_errors;
      fail_.set("receive failed", errno);
      return -1;
    }
    if (decode_can_datagram(buf, static_cast<std::size_t>(n), out) != CanDatagramStatus::Ok) {
      ++stats_.receive_errors;
      return 0;
    }
    if (out.error) {
      count_can_error_frame(out, stats_);
    } else {
      ++stats_.received;
    }
    return 1;
  }
  const CanBusStats& stats() const override { return stats_; }
  std::string error() const override { return fail_.text("can socket", "to " + address_); }
  std::string name() const override { return "socket:" + address_; }

 private:
  std::string address_;
  int fd_ = -1;
  CanBusStats stats_;
  CanFailure fail_;
};

}  // namespace

std::size_t encode_can_datagram(const CanFrame& f, std::uint8_t* out) {
  std::memset(out, 0, kCanDatagramBytes);
  out[0] = 'T';
  out[1] = 'C';
  out[2] = 'A';
  out[3] = 'N';
  out[4] = 1;
  out[5] = static_cast<std::uint8_t>((f.extended ? 1U : 0U) | (f.rtr ? 2U : 0U) |
                                     (f.error ? 4U : 0U));
  out[6] = f.dlc;
  put_u32(out + 8, f.id);
  const auto stamp = static_cast<std::uint64_t>(f.stamp_ns);
  put_u32(out + 12, static_cast<std::uint32_t>(stamp & 0xFFFFFFFFULL));
  put_u32(out + 16, static_cast<std::uint32_t>(stamp >> 32));
  const std::size_t dlc = f.dlc > 8 ? 8 : f.dlc;
  for (std::size_t i = 0; i < dlc; ++i) out[20 + i] = f.data[i];
  return kCanDatagramBytes;
}

CanDatagramStatus decode_can_datagram(const std::uint8_t* p, std::size_t n, CanFrame& out) {
  if (n != kCanDatagramBytes) return CanDatagramStatus::WrongSize;
  if (p[0] != 'T' || p[1] != 'C' || p[2] != 'A' || p[3] != 'N') return CanDatagramStatus::BadMagic;
  if (p[4] != 1) return CanDatagramStatus::BadVersion;
  if (p[6] > 8) return CanDatagramStatus::BadDlc;
  CanFrame f;
  f.extended = (p[5] & 1U) != 0;
  f.rtr = (p[5] & 2U) != 0;
  f.error = (p[5] & 4U) != 0;
  f.dlc = p[6];
  f.id = get_u32(p + 8) & (f.extended ? 0x1FFFFFFFU : 0x7FFU);
  const std::uint64_t stamp =
      static_cast<std::uint64_t>(get_u32(p + 12)) | (static_cast<std::uint64_t>(get_u32(p + 16)) << 32);
  f.stamp_ns = static_cast<std::int64_t>(stamp);
  for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = p[20 + i];
  out = f;
  return CanDatagramStatus::Ok;
}

const char* to_string(CanDatagramStatus s) {
  switch (s) {
    case CanDatagramStatus::Ok: return "ok";
    case CanDatagramStatus::WrongSize: return "datagram is not 28 bytes";
    case CanDatagramStatus::BadMagic: return "bad magic (expected TCAN)";
    case CanDatagramStatus::BadVersion: return "unknown version";
    case CanDatagramStatus::BadDlc: return "dlc above 8";
  }
  return "?";
}

CanSocketReceiver::CanSocketReceiver(std::uint16_t port) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw CanOpenError(std::string("can receiver: socket(): ") + std::strerror(errno));
  const int rcvbuf = 1 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) < 0) {
    const int e = errno;
    ::close(fd_);
    throw CanOpenError("can receiver: bind 127.0.0.1:" + std::to_string(port) + ": " +
                       std::strerror(e));
  }
  socklen_t len = sizeof(a);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

CanSocketReceiver::~CanSocketReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

int CanSocketReceiver::receive(CanFrame& out, std::int64_t timeout_ns) {
  const std::int64_t until = clock_ns(CLOCK_MONOTONIC) + (timeout_ns > 0 ? timeout_ns : 0);
  for (;;) {
    const std::int64_t left = until - clock_ns(CLOCK_MONOTONIC);
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(left));
    if (r == 0) return 0;
    if (r < 0) {
      if (errno == EINTR) continue;
      return -1;
    }
    std::uint8_t buf[64];
    sockaddr_in from{};
    socklen_t from_len = sizeof(from);
    const ssize_t n = ::recvfrom(fd_, buf, sizeof(buf), 0, reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return -1;
    }
    last_arrival_ns_ = clock_ns(CLOCK_MONOTONIC);
    if (from.sin_family == AF_INET && from.sin_addr.s_addr == htonl(INADDR_LOOPBACK)) peer_port_.store(ntohs(from.sin_port), std::memory_order_relaxed);
    if (decode_can_datagram(buf, static_cast<std::size_t>(n), out) == CanDatagramStatus::Ok) {
      return 1;
    }
    ++malformed_;
  }
}

int CanSocketReceiver::send_back(const CanFrame& f) {
  const std::uint16_t peer = peer_port_.load(std::memory_order_relaxed);
  if (peer == 0) return -1;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(peer);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::uint8_t buf[kCanDatagramBytes];
  const std::size_t n = encode_can_datagram(f, buf);
  return ::sendto(fd_, buf, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) == static_cast<ssize_t>(n) ? 1 : -1;
}

}  // namespace terraind::hal

namespace terraind::hal {
std::unique_ptr<CanBus> open_can_socket(const std::string& address) {
  return std::make_unique<CanSocketBus>(address);
}
}  // namespace terraind::hal
