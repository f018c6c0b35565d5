// SocketCAN back-end (the vehicle): a CAN_RAW socket bound to one interface, non-blocking
// send, error frames enabled (bus-off, controller state, no-ack, tx timeouts) and the kernel's
// receive-drop counter (SO_RXQ_OVFL). <linux/can.h> stays in this file.
// On a kernel without AF_CAN (this build machine) socket() fails with EAFNOSUPPORT and
// open_socketcan throws a message saying so.
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "terraind/hal/can_bus.hpp"
#include "../clock.hpp"
#include "can_failure.hpp"

namespace terraind::hal {

static_assert(kCanErrTxTimeout == CAN_ERR_TX_TIMEOUT && kCanErrCrtl == CAN_ERR_CRTL && kCanErrAck == CAN_ERR_ACK &&
              kCanErrBusOff == CAN_ERR_BUSOFF && kCanErrBusError == CAN_ERR_BUSERROR &&
              kCanErrRestarted == CAN_ERR_RESTARTED);
static_assert(kCanErrCrtlRxWarning == CAN_ERR_CRTL_RX_WARNING && kCanErrCrtlTxWarning == CAN_ERR_CRTL_TX_WARNING &&
              kCanErrCrtlRxPassive == CAN_ERR_CRTL_RX_PASSIVE && kCanErrCrtlTxPassive == CAN_ERR_CRTL_TX_PASSIVE);

namespace {

class SocketCanBus final : public CanBus {
 public:
  explicit SocketCanBus(const std::string& iface) : iface_(iface) {
    if (iface.empty() || iface.size() >= IFNAMSIZ) {
      throw CanOpenError("socketcan: interface name '" + iface + "' empty or too long");
    }
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) {
      const int e = errno;
      std::string msg = "socketcan: socket(PF_CAN, SOCK_RAW, CAN_RAW) for '" + iface +
                        "' failed: " + std::strerror(e);
      if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) {
        msg += " (this kernel has no AF_CAN/CAN_RAW: load the can and can-raw modules, or set "
               "can.backend to log or socket)";
      }
      throw CanOpenError(msg);
    }
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, iface.c_str(), iface.size() + 1);
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
      const int e = errno;
      ::close(fd_);
      throw CanOpenError("socketcan: no CAN interface '" + iface + "': " + std::strerror(e) +
                         " (check can.interface and `ip link show " + iface + "`)");
    }
    // Error frames: the bus state changes we count and report.
    const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_BUSOFF |
                                    CAN_ERR_ACK | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
    ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask));
    // No data frames: terraind only sends on the vehicle bus, and the other ECUs' traffic would
    // fill the socket's receive queue (error frames still come).
    ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0);
    // Own frames are not looped back to this socket.
    const int recv_own = 0;
    ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &recv_own, sizeof(recv_own));
    const int ovfl = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &ovfl, sizeof(ovfl));
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
      const int e = errno;
      ::close(fd_);
      throw CanOpenError("socketcan: bind to '" + iface + "' failed: " + std::strerror(e));
    }
  }
  ~SocketCanBus() override {
    if (fd_ >= 0) ::close(fd_);
  }
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  int send(const CanFrame& f) override {
    if (f.dlc > 8 || f.error) {
      ++stats_.send_errors;
      fail_.set("refusing to send an error frame or dlc > 8");
      return -1;
    }
    can_frame cf{};
    cf.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
    if (f.rtr) cf.can_id |= CAN_RTR_FLAG;
    cf.can_dlc = f.dlc;
    std::memcpy(cf.data, f.data.data(), 8);
    const ssize_t w = ::write(fd_, &cf, sizeof(cf));
    if (w == static_cast<ssize_t>(sizeof(cf))) {
      ++stats_.sent;
      return 1;
    }
    stats_.last_errno = errno;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      ++stats_.overflows;  // the interface's tx queue is full: the bus is congested or off
      return 0;
    }
    ++stats_.send_errors;
    if (w < 0) fail_.set("write failed", errno);
    else fail_.set("short write");
    return -1;
  }

  int receive(CanFrame& out, std::int64_t timeout_ns) override {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(timeout_ns));
    if (r == 0) return 0;
    if (r < 0) {
      if (errno == EINTR) return 0;
      stats_.last_errno = errno;
      ++stats_.receive_errors;
      return -1;
    }
    can_frame cf{};
    iovec iov{&cf, sizeof(cf)};
    alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof(ctrl);
    const ssize_t n = ::recvmsg(fd_, &msg, 0);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
      stats_.last_errno = errno;
      ++stats_.receive_errors;
      fail_.set("read failed", errno);
      return -1;
    }
    if (n != static_cast<ssize_t>(sizeof(cf)) || cf.can_dlc > 8) {
      ++stats_.receive_errors;  // CAN FD or truncated: not ours
      return 0;
    }
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t dropped = 0;
        std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
        stats_.rx_dropped = dropped;  // the kernel reports the running total
      }
    }
    out = CanFrame{};
    out.stamp_ns = clock_ns(CLOCK_REALTIME);
    out.dlc = cf.can_dlc;
    std::memcpy(out.data.data(), cf.data, 8);
    if ((cf.can_id & CAN_ERR_FLAG) != 0) {
      out.error = true;
      out.id = cf.can_id & CAN_ERR_MASK;
      count_can_error_frame(out, stats_);
      return 1;
    }
    out.extended = (cf.can_id & CAN_EFF_FLAG) != 0;
    out.rtr = (cf.can_id & CAN_RTR_FLAG) != 0;
    out.id = out.extended ? (cf.can_id & CAN_EFF_MASK) : (cf.can_id & CAN_SFF_MASK);
    ++stats_.received;
    return 1;
  }

  const CanBusStats& stats() const override { return stats_; }
  std::string error() const override { return fail_.text("socketcan", "on '" + iface_ + "'"); }
  std::string name() const override { return "socketcan:" + iface_; }

 private:
  std::string iface_;
  int fd_ = -1;
  CanBusStats stats_;
  CanFailure fail_;
};

}  // namespace

std::unique_ptr<CanBus> open_socketcan(const std::string& interface) {
  return std::make_unique<SocketCanBus>(interface);
}

}  // namespace terraind::hal
