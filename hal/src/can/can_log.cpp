// can-utils log back-end: the `candump -l` format `(sec.usec) IFACE ID#DATA` that canplayer
// and `log2asc` read. One write(2) per frame into a file opened at start-up: no stdio
// buffering, no allocation per frame, and a crash leaves every frame sent so far on disk.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "terraind/hal/can_bus.hpp"
#include "../clock.hpp"
#include "can_failure.hpp"

namespace terraind::hal {

namespace {

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

class CanLogBus final : public CanBus {
 public:
  CanLogBus(const std::filesystem::path& path, std::string iface)
      : path_(path), iface_(std::move(iface)) {
    if (iface_.empty() || iface_.size() > 32 || iface_.find_first_of(" \t\n#()") != std::string::npos) {
      throw CanOpenError("can log: interface name '" + iface_ + "' unusable in a log line");
    }
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) {
      throw CanOpenError("can log: cannot create '" + path.string() + "': " + std::strerror(errno));
    }
  }
  ~CanLogBus() override {
    if (fd_ >= 0) ::close(fd_);
  }
  CanLogBus(const CanLogBus&) = delete;
  CanLogBus& operator=(const CanLogBus&) = delete;

  int send(const CanFrame& frame) override {
    if (frame.dlc > 8) {
      ++stats_.send_errors;
      fail_.set("dlc above 8");
      return -1;
    }
    CanFrame f = frame;
    if (f.stamp_ns == 0) f.stamp_ns = clock_ns(CLOCK_REALTIME);
    char line[kCanLogLineMax];
    const std::size_t n = format_can_log_line(f, iface_.c_str(), line);
    const ssize_t w = ::write(fd_, line, n);
    if (w != static_cast<ssize_t>(n)) {
      stats_.last_errno = errno;
      ++stats_.send_errors;
      if (w < 0) fail_.set("write failed", errno);
      else fail_.set("short write");
      return -1;
    }
    ++stats_.sent;
    return 1;
  }
  int receive(CanFrame&, std::int64_t) override { return 0; }
  const CanBusStats& stats() const override { return stats_; }
  std::string error() const override { return fail_.text("can log", "on '" + path_.string() + "'"); }
  std::string name() const override { return "log:" + path_.string(); }

 private:
  std::filesystem::path path_;
  std::string iface_;
  int fd_ = -1;
  CanBusStats stats_;
  CanFailure fail_;
};

}  // namespace

std::size_t format_can_log_line(const CanFrame& f, const char* iface, char* out) {
  // "(%010lld.%06lld) %s %03X#..." written by hand: snprintf is fine too, but this keeps the
  // hot path free of locale and varargs.
  std::int64_t ns = f.stamp_ns < 0 ? 0 : f.stamp_ns;
  std::int64_t sec = ns / 1000000000LL;
  std::int64_t usec = (ns % 1000000000LL) / 1000;
  char* p = out;
  *p++ = '(';
  char digits[24];
  int nd = 0;
  do {
    digits[nd++] = static_cast<char>('0' + sec % 10);
    sec /= 10;
  } while (sec > 0 && nd < 20);
  while (nd < 10) digits[nd++] = '0';  // candump pads seconds to 10 digits
  while (nd > 0) *p++ = digits[--nd];
  *p++ = '.';
  for (int i = 5; i >= 0; --i) {
    p[i] = static_cast<char>('0' + usec % 10);
    usec /= 10;
  }
  p += 6;
  *p++ = ')';
  *p++ = ' ';
  for (std::size_t i = 0; i < 32 && iface[i] != '\0'; ++i) *p++ = iface[i];
  *p++ = ' ';
  std::uint32_t id = f.id;
  if (f.error) id |= 0x20000000U;  // candump writes error frames with CAN_ERR_FLAG, 8 digits
  const int id_digits = (f.extended || f.error) ? 8 : 3;
  for (int i = id_digits - 1; i >= 0; --i) *p++ = kHex[(id >> (4 * i)) & 0xFU];
  *p++ = '#';
  if (f.rtr) {
    *p++ = 'R';
    // can-utils writes a remote request's DLC after the R when it is not zero
    if (f.dlc > 0 && f.dlc <= 8) *p++ = static_cast<char>('0' + f.dlc);
  } else {
    const std::size_t dlc = f.dlc > 8 ? 8 : f.dlc;
    for (std::size_t i = 0; i < dlc; ++i) {
      *p++ = kHex[f.data[i] >> 4];
      *p++ = kHex[f.data[i] & 0xFU];
    }
  }
  *p++ = '\n';
  return static_cast<std::size_t>(p - out);
}

CanLogParse parse_can_log_line(const char* line, std::size_t n, CanFrame& out,
                               std::string* iface_out) {
  while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) --n;
  std::size_t i = 0;
  while (i < n && line[i] == ' ') ++i;
  if (i == n || line[i] == '#') return CanLogParse::Comment;
  if (line[i] != '(') return CanLogParse::Malformed;
  ++i;
  std::int64_t sec = 0;
  std::size_t nd = 0;
  while (i < n && line[i] >= '0' && line[i] <= '9' && nd < 18) {
    sec = sec * 10 + (line[i++] - '0');
    ++nd;
  }
  if (nd == 0 || i >= n || line[i] != '.') return CanLogParse::Malformed;
  ++i;
  std::int64_t usec = 0;
  nd = 0;
  while (i < n && line[i] >= '0' && line[i] <= '9') {
    if (nd < 6) usec = usec * 10 + (line[i] - '0');
    ++i;
    ++nd;
  }
  if (nd == 0) return CanLogParse::Malformed;
  for (; nd < 6; ++nd) usec *= 10;
  if (i + 1 >= n || line[i] != ')' || line[i + 1] != ' ') return CanLogParse::Malformed;
  i += 2;
  const std::size_t if_begin = i;
  while (i < n && line[i] != ' ') ++i;
  if (i == if_begin || i >= n) return CanLogParse::Malformed;
  const std::size_t if_end = i;
  ++i;
  const std::size_t id_begin = i;
  std::uint32_t id = 0;
  while (i < n && line[i] != '#') {
    const int h = hex_value(line[i]);
    if (h < 0 || i - id_begin >= 8) return CanLogParse::Malformed;
    id = (id << 4) | static_cast<std::uint32_t>(h);
    ++i;
  }
  const std::size_t id_len = i - id_begin;
  if (i >= n || (id_len != 3 && id_len != 8)) return CanLogParse::Malformed;
  ++i;  // '#'
  CanFrame f;
  f.extended = id_len == 8;
  f.error = f.extended && (id & 0x20000000U) != 0;
  f.id = f.extended ? (id & 0x1FFFFFFFU) : id;
  if (!f.extended && id > 0x7FF) return CanLogParse::Malformed;
  if (f.error) f.extended = false;
  if (i < n && (line[i] == 'R' || line[i] == 'r')) {
    f.rtr = true;
    ++i;
    if (i < n && line[i] >= '0' && line[i] <= '8') f.dlc = static_cast<std::uint8_t>(line[i++] - '0');
  } else {
    std::size_t b = 0;
    while (i + 1 < n && line[i] != ' ') {
      const int hi = hex_value(line[i]);
      const int lo = hex_value(line[i + 1]);
      if (hi < 0 || lo < 0 || b >= 8) return CanLogParse::Malformed;
      f.data[b++] = static_cast<std::uint8_t>((hi << 4) | lo);
      i += 2;
    }
    if (i < n && line[i] != ' ') return CanLogParse::Malformed;  // odd number of hex digits
    f.dlc = static_cast<std::uint8_t>(b);
  }
  f.stamp_ns = sec * 1000000000LL + usec * 1000LL;
  out = f;
  if (iface_out != nullptr) iface_out->assign(line + if_begin, if_end - if_begin);
  return CanLogParse::Ok;
}

std::unique_ptr<CanBus> open_can_log(const std::filesystem::path& path, const std::string& iface) {
  return std::make_unique<CanLogBus>(path, iface);
}

}  // namespace terraind::hal
