// A pseudo-terminal pair for the tests of serial ports and their readers: a tty with the
// kernel's line discipline, as a USB-serial adapter has.
#pragma once

#include <gtest/gtest.h>

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

namespace terraind::test {

/// A pseudo-terminal pair: the test writes the device's side (master), the port under test
/// opens the slave by its path.
class Pty {
 public:
  Pty() {
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
      error_ = std::strerror(errno);
      return;
    }
    const char* name = ::ptsname(master_);
    if (name == nullptr) {
      error_ = std::strerror(errno);
      return;
    }
    slave_ = name;
  }
  ~Pty() { close(); }
  void close() {
    if (master_ >= 0) ::close(master_);
    master_ = -1;
  }
  [[nodiscard]] bool ok() const { return !slave_.empty(); }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::string& slave() const { return slave_; }
  [[nodiscard]] int master() const { return master_; }
  /// Writes everything (blocking while the line discipline's buffer is full).
  void write_all(const std::uint8_t* p, std::size_t n) const {
    while (n > 0) {
      const ssize_t k = ::write(master_, p, n);
      if (k < 0 && errno == EINTR) continue;
      ASSERT_GT(k, 0) << std::strerror(errno);
      p += k;
      n -= static_cast<std::size_t>(k);
    }
  }

 private:
  int master_ = -1;
  std::string slave_;
  std::string error_;
};

#define REQUIRE_PTY(pty)                                                          \
  do {                                                                            \
    if (!(pty).ok()) GTEST_SKIP() << "no pseudo-terminals here: " << (pty).error(); \
  } while (0)

}  // namespace terraind::test
