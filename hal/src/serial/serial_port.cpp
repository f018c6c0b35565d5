// termios serial port and the file replay port (serial_port.hpp).
#include "terraind/hal/serial_port.hpp"
#include "../clock.hpp"

#include <fcntl.h>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace terraind::hal {
namespace {

/// One read(2) into `out` (retried on EINTR), stamped right after it returns; a read that
/// got bytes is counted. Returns what read(2) returned.
ssize_t read_counted(int fd, std::span<std::uint8_t> out, SerialStats& stats, SerialRead& r) {
  ssize_t got = 0;
  do {
    got = ::read(fd, out.data(), out.size());
  } while (got < 0 && errno == EINTR);
  r.arrival_ns = clock_ns(CLOCK_MONOTONIC);
  if (got > 0) {
    r.status = ReadStatus::Ok;
    r.bytes = static_cast<std::size_t>(got);
    ++stats.reads;
    stats.bytes += r.bytes;
  }
  return got;
}

}  // namespace

bool tty_speed(int baud, unsigned& speed) {
  struct Rate {
    int baud;
    speed_t speed;
  };
  static constexpr Rate kRates[] = {
      {1200, B1200},       {2400, B2400},       {4800, B4800},       {9600, B9600},
      {19200, B19200},     {38400, B38400},     {57600, B57600},     {115200, B115200},
      {230400, B230400},   {460800, B460800},   {500000, B500000},   {576000, B576000},
      {921600, B921600},   {1000000, B1000000}, {1152000, B1152000}, {1500000, B1500000},
      {2000000, B2000000}, {2500000, B2500000}, {3000000, B3000000}, {3500000, B3500000},
      {4000000, B4000000}};
  for (const Rate& r : kRates) {
    if (r.baud == baud) {
      speed = r.speed;
      return true;
    }
  }
  return false;
}

TtySerialPort::TtySerialPort(const TtyConfig& config) : device_(config.device), baud_(config.baud) {
  if (!tty_speed(config.baud, speed_)) {
    throw std::runtime_error("serial port '" + device_ + "': baud rate " + std::to_string(config.baud) +
                             " is not a termios rate (1200 ... 4000000, e.g. 115200, 460800, 921600)");
  }
  const std::string why = open_configured();
  if (!why.empty()) {
    if (config.must_open) throw std::runtime_error(why);
    error_ = why;
    return;
  }
  (void)stats();
}

std::string TtySerialPort::open_configured() {
  const std::string where = "serial port '" + device_ + "'";
  const int fd = ::open(device_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return where + ": cannot open: " + std::strerror(errno);
  termios t{};
  if (!::isatty(fd) || ::tcgetattr(fd, &t) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return where + ": not a terminal device (" + why + ")";
  }
  // Raw: no input translation (CR/NL, parity marking, XON/XOFF), no output processing, no
  // echo or canonical lines or signals; 8N1, receiver on, modem lines ignored.
  t.c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF | IXANY);
  t.c_oflag &= ~static_cast<tcflag_t>(OPOST);
  t.c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  t.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  t.c_cflag |= static_cast<tcflag_t>(CS8 | CREAD | CLOCAL);
  // Non-blocking reads return what is there; poll() does the waiting.
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, static_cast<speed_t>(speed_)) != 0 || ::cfsetospeed(&t, static_cast<speed_t>(speed_)) != 0 ||
      ::tcsetattr(fd, TCSANOW, &t) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return where + ": cannot set raw mode at " + std::to_string(baud_) + " baud: " + why;
  }
  // tcsetattr succeeds when any of the settings took (POSIX): read them back, so that a
  // driver that cannot run at the rate is named here, not later as checksum failures.
  termios got{};
  if (::tcgetattr(fd, &got) != 0 || ::cfgetispeed(&got) != static_cast<speed_t>(speed_) ||
      ::cfgetospeed(&got) != static_cast<speed_t>(speed_) || (got.c_cflag & CSIZE) != CS8 ||
      (got.c_lflag & ICANON) != 0) {
    ::close(fd);
    return where + ": the driver did not take raw 8N1 at " + std::to_string(baud_) +
           " baud (the settings read back differ)";
  }
  // Bytes that came in before the port was configured belong to no known rate: drop them.
  ::tcflush(fd, TCIFLUSH);
  fd_ = fd;
  return "";
}

bool TtySerialPort::reopen() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  const std::string why = open_configured();
  if (!why.empty()) {
    error_ = why;
    return false;
  }
  ++stats_.reopens;
  error_.clear();
  return true;
}

TtySerialPort::~TtySerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

SerialRead TtySerialPort::read(std::span<std::uint8_t> out, std::int64_t timeout_ns) {
  SerialRead r;
  if (out.empty()) return r;
  if (fd_ < 0) {  // lost, and not reopened yet
    ++stats_.errors;
    r.status = ReadStatus::Error;
    return r;
  }
  pollfd p{fd_, POLLIN, 0};
  int n = 0;
  do {
    n = ::poll(&p, 1, poll_ms(timeout_ns));
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    error_ = "serial port '" + device_ + "': poll: " + std::strerror(errno);
    ++stats_.errors;
    r.status = ReadStatus::Error;
    return r;
  }
  if (n == 0) {
    ++stats_.timeouts;
    return r;
  }
  const ssize_t got = read_counted(fd_, out, stats_, r);
  if (got > 0) return r;
  if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
    ++stats_.timeouts;
    return r;
  }
  // Readable but nothing to read (got == 0), or POLLHUP / POLLERR: the device went away
  // (a USB adapter unplugged, the other end of a pty closed).
  error_ = "serial port '" + device_ + "': " + (got < 0 ? std::strerror(errno) : "hung up");
  ++stats_.errors;
  r.status = ReadStatus::Error;
  return r;
}

bool TtySerialPort::write(std::span<const std::uint8_t> bytes) {
  if (fd_ < 0) return false;  // error() says why it was lost
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, 100) > 0) continue;
    }
    error_ = "serial port '" + device_ + "': write: " + (n < 0 ? std::strerror(errno) : "nothing written");
    ++stats_.errors;
    return false;
  }
  return true;
}

const SerialStats& TtySerialPort::stats() {
  serial_icounter_struct c{};
  if (fd_ >= 0 && ::ioctl(fd_, TIOCGICOUNT, &c) == 0) {
    stats_.uart_counts_available = true;
    stats_.overruns = static_cast<std::uint64_t>(c.overrun);
    stats_.buffer_overruns = static_cast<std::uint64_t>(c.buf_overrun);
    stats_.framing_errors = static_cast<std::uint64_t>(c.frame);
    stats_.parity_errors = static_cast<std::uint64_t>(c.parity);
    stats_.breaks = static_cast<std::uint64_t>(c.brk);
  } else {
    stats_.uart_counts_available = false;
  }
  return stats_;
}

FileSerialPort::FileSerialPort(const std::string& path, std::size_t chunk)
    : path_(path), chunk_(std::max<std::size_t>(chunk, 1)) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error("serial replay '" + path + "': cannot open: " + std::strerror(errno));
}

FileSerialPort::~FileSerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

SerialRead FileSerialPort::read(std::span<std::uint8_t> out, std::int64_t timeout_ns) {
  (void)timeout_ns;
  SerialRead r;
  if (out.empty()) return r;
  const ssize_t got = read_counted(fd_, out.first(std::min(out.size(), chunk_)), stats_, r);
  if (got == 0) {
    r.status = ReadStatus::End;
  } else if (got < 0) {
    error_ = "serial replay '" + path_ + "': " + std::strerror(errno);
    ++stats_.errors;
    r.status = ReadStatus::Error;
  }
  return r;
}

bool FileSerialPort::reopen() {
  error_ = "serial replay '" + path_ + "': a recording is not reopened";
  return false;
}

bool FileSerialPort::write(std::span<const std::uint8_t> bytes) {
  written_ += bytes.size();
  return true;
}

}  // namespace terraind::hal
