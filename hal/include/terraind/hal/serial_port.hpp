// Serial ports: the IMU (Xbus), the GPS (NMEA 0183) and the radar speed sensor (STYLE.md
// habit 1: a narrow interface with a real back-end, a termios tty, and a replay one, a file of
// recorded bytes). The byte parsers (xbus.hpp, nmea.hpp) stay separate from this I/O (PX4
// style): a reader hands each chunk to its framer.
// Plain types only in this header.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "terraind/hal/packet_source.hpp"

namespace terraind::hal {

/// One read: `bytes` bytes were copied into the caller's buffer, the first of them arrived at
/// about `arrival_ns` (CLOCK_MONOTONIC, taken right after the read returns: a serial driver
/// keeps no per-byte stamps).
struct SerialRead {
  ReadStatus status = ReadStatus::Timeout;
  std::size_t bytes = 0;
  std::int64_t arrival_ns = 0;
};

/// Counters every serial port keeps. The UART's own error counts come from the driver
/// (TIOCGICOUNT) where it has them; a pseudo-terminal or USB adapter without them reports
/// `uart_counts_available == false` and zeros.
struct SerialStats {
  std::uint64_t reads = 0;         ///< reads that returned bytes
  std::uint64_t bytes = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t errors = 0;        ///< failed reads (see error())
  std::uint64_t reopens = 0;       ///< times reopen() brought the device back
  bool uart_counts_available = false;
  std::uint64_t overruns = 0;      ///< bytes the UART lost: its FIFO overflowed
  std::uint64_t buffer_overruns = 0;  ///< bytes the tty layer lost: its buffer was full
  std::uint64_t framing_errors = 0;
  std::uint64_t parity_errors = 0;
  std::uint64_t breaks = 0;
};

class SerialPort {
 public:
  virtual ~SerialPort() = default;
  /// Reads what is there, up to out.size() bytes, waiting at most `timeout_ns` for the first
  /// (0: only what is already buffered). No allocation.
  [[nodiscard]] virtual SerialRead read(std::span<std::uint8_t> out, std::int64_t timeout_ns) = 0;
  /// Writes all of `bytes` (commands to the device); false on error (see error()).
  [[nodiscard]] virtual bool write(std::span<const std::uint8_t> bytes) = 0;
  /// Refreshes the UART counts (an ioctl; not for the hot path) and returns the counters.
  [[nodiscard]] virtual const SerialStats& stats() = 0;
  [[nodiscard]] virtual std::string error() const = 0;
  /// Closes the device and opens it again by the same path, configured as at the start: after
  /// a failed read (a USB adapter unplugged and plugged back, re-enumerated behind its
  /// /dev/serial/by-id link). False, with error() saying why, while it is not back (or for a
  /// port that cannot be reopened); reads fail until a reopen succeeds.
  [[nodiscard]] virtual bool reopen() = 0;
};

struct TtyConfig {
  std::string device;        ///< /dev/ttyUSB0, /dev/serial/by-id/..., a pty's slave
  int baud = 115200;         ///< one of the termios rates 1200 .. 4000000
  /// false: a device that cannot be opened now is not an error; the port starts lost (reads
  /// fail, error() says why) until reopen() finds it. A bad rate is refused either way.
  bool must_open = true;
};

/// A termios tty in raw mode: 8 data bits, no parity, one stop bit, no flow control, no
/// echo, no line editing or character translation (Xbus is binary). Opened non-blocking and
/// not as the controlling terminal; waiting is poll(2).
class TtySerialPort final : public SerialPort {
 public:
  /// Opens and configures the device; throws std::runtime_error naming the device and what
  /// failed (not found, not a terminal, an unsupported rate, ...): start-up error tier. With
  /// must_open false only an unsupported rate throws.
  explicit TtySerialPort(const TtyConfig& config);
  ~TtySerialPort() override;
  TtySerialPort(const TtySerialPort&) = delete;
  TtySerialPort& operator=(const TtySerialPort&) = delete;

  [[nodiscard]] SerialRead read(std::span<std::uint8_t> out, std::int64_t timeout_ns) override;
  [[nodiscard]] bool write(std::span<const std::uint8_t> bytes) override;
  [[nodiscard]] const SerialStats& stats() override;
  [[nodiscard]] std::string error() const override { return error_; }
  [[nodiscard]] bool reopen() override;
  /// False while the device is lost (or, with must_open false, not found yet).
  [[nodiscard]] bool is_open() const { return fd_ >= 0; }

 private:
  /// Opens and configures device_ into fd_; "" on success, else what failed (fd_ stays -1).
  std::string open_configured();
  std::string device_;
  int baud_ = 0;
  unsigned speed_ = 0;
  int fd_ = -1;
  SerialStats stats_;
  std::string error_;
};

/// Replays a file of bytes recorded from a port (Xsens output.bin, a GPS log), `chunk`
/// bytes per read, as fast as it is asked; End at the end of the file. Writes are taken and
/// dropped (the device is not there), counted in `written_bytes`.
class FileSerialPort final : public SerialPort {
 public:
  /// Throws std::runtime_error naming the file when it cannot be opened.
  explicit FileSerialPort(const std::string& path, std::size_t chunk = 64);
  ~FileSerialPort() override;
  FileSerialPort(const FileSerialPort&) = delete;
  FileSerialPort& operator=(const FileSerialPort&) = delete;

  [[nodiscard]] SerialRead read(std::span<std::uint8_t> out, std::int64_t timeout_ns) override;
  [[nodiscard]] bool write(std::span<const std::uint8_t> bytes) override;
  [[nodiscard]] const SerialStats& stats() override { return stats_; }
  [[nodiscard]] std::string error() const override { return error_; }
  /// A recording is not reopened: false.
  [[nodiscard]] bool reopen() override;
  [[nodiscard]] std::uint64_t written_bytes() const { return written_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::size_t chunk_;
  SerialStats stats_;
  std::string error_;
  std::uint64_t written_ = 0;
};

/// The termios speed constant for a rate in baud; false for a rate termios does not have.
[[nodiscard]] bool tty_speed(int baud, unsigned& speed);

}  // namespace terraind::hal
