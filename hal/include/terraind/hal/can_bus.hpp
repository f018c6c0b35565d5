// The vehicle bus (DESIGN.md "CAN"): a CAN frame as a plain value and one interface with three
// back-ends: SocketCAN (the vehicle), a can-utils log file (replay, `canplayer`-readable) and a
// UDP datagram socket on 127.0.0.1 that a test ECU reads. No <linux/can.h> in this header.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

namespace terraind::hal {

/// Standard (11-bit) or extended (29-bit) CAN 2.0 frame.
struct CanFrame {
  std::uint32_t id = 0;             ///< without flag bits
  std::uint8_t dlc = 0;             ///< 0..8
  bool extended = false;            ///< 29-bit identifier
  bool rtr = false;                 ///< remote transmission request
  bool error = false;               ///< SocketCAN error frame (id holds the error class)
  std::array<std::uint8_t, 8> data{};
  std::int64_t stamp_ns = 0;        ///< wall-clock time (CLOCK_REALTIME) of send / receipt
};

/// Per-bus counters (ArduPilot AP_HAL style); nothing fails without being counted here.
struct CanBusStats {
  std::uint64_t sent = 0;            ///< frames handed to the bus
  std::uint64_t send_errors = 0;     ///< send() returned -1
  std::uint64_t overflows = 0;       ///< send() returned 0: transmit queue full
  std::uint64_t received = 0;        ///< data frames received
  std::uint64_t receive_errors = 0;  ///< read failures and malformed frames
  std::uint64_t rx_dropped = 0;      ///< frames the kernel dropped (SO_RXQ_OVFL)
  std::uint64_t error_frames = 0;    ///< SocketCAN error frames seen
  std::uint64_t bus_off = 0;         ///< bus-off events
  std::uint64_t error_passive = 0;   ///< controller went error passive / warning
  std::uint64_t tx_timeouts = 0;     ///< transmission timeouts reported by the controller
  std::uint64_t no_ack = 0;          ///< frames nobody acknowledged
  int last_errno = 0;
};

// SocketCAN error frames: the class bits in the frame's id and the controller state in its
// data[1] (the values of <linux/can/error.h>, which stays out of this header; socketcan.cpp
// checks them). The socket back-end carries error frames with the same values.
inline constexpr std::uint32_t kCanErrTxTimeout = 0x001;
inline constexpr std::uint32_t kCanErrCrtl = 0x004;
inline constexpr std::uint32_t kCanErrAck = 0x020;
inline constexpr std::uint32_t kCanErrBusOff = 0x040;
inline constexpr std::uint32_t kCanErrBusError = 0x080;
inline constexpr std::uint32_t kCanErrRestarted = 0x100;
inline constexpr std::uint8_t kCanErrCrtlRxWarning = 0x04;
inline constexpr std::uint8_t kCanErrCrtlTxWarning = 0x08;
inline constexpr std::uint8_t kCanErrCrtlRxPassive = 0x10;
inline constexpr std::uint8_t kCanErrCrtlTxPassive = 0x20;

/// Counts the error frame `f` (f.error, f.id its class bits) into `s`: error_frames, and
/// bus_off, error_passive (passive or warning), tx_timeouts, no_ack by its classes.
void count_can_error_frame(const CanFrame& f, CanBusStats& s);

class CanBus {
 public:
  virtual ~CanBus() = default;
  /// Non-blocking. Returns 1 sent, 0 no space (queue full; counted as overflow), -1 error.
  [[nodiscard]] virtual int send(const CanFrame& frame) = 0;
  /// Waits at most `timeout_ns` for a frame. 1 received (data or error frame), 0 nothing, -1
  /// error. Back-ends that cannot receive (the log file) return 0.
  [[nodiscard]] virtual int receive(CanFrame& out, std::int64_t timeout_ns) = 0;
  [[nodiscard]] virtual const CanBusStats& stats() const = 0;
  /// Text of the last error (empty when none).
  [[nodiscard]] virtual std::string error() const = 0;
  /// "socketcan:can0", "log:commands.log", "socket:127.0.0.1:29536".
  [[nodiscard]] virtual std::string name() const = 0;
};

/// Plain options of the CAN library (the daemon fills them from the `can:` section).
struct CanBusOptions {
  std::string backend = "log";                     ///< socketcan | log | socket
  std::string interface = "can0";                  ///< SocketCAN interface; IFACE in the log
  std::filesystem::path log_path = "commands.log";
  std::string socket_address = "127.0.0.1:29536";  ///< the test ECU's UDP port on loopback
};

/// Start-up error of a bus (names the back-end, the interface/path and the reason).
struct CanOpenError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Opens the back-end named in `opt.backend`; throws CanOpenError.
std::unique_ptr<CanBus> open_can_bus(const CanBusOptions& opt);
std::unique_ptr<CanBus> open_socketcan(const std::string& interface);
/// Creates / truncates the log file.
std::unique_ptr<CanBus> open_can_log(const std::filesystem::path& path, const std::string& iface);
/// `address` is host:port and must be 127.0.0.1 (tests never leave the machine).
std::unique_ptr<CanBus> open_can_socket(const std::string& address);

// ---- can-utils log format: "(1700000000.123456) can0 100#0011223344556677" ----

/// Formats one log line (with '\n') into `out` (at least kCanLogLineMax bytes); returns its
/// length. Standard ids as 3 hex digits, extended as 8, data in upper-case hex, "R" for RTR.
inline constexpr std::size_t kCanLogLineMax = 96;
std::size_t format_can_log_line(const CanFrame& f, const char* iface, char* out);

enum class CanLogParse { Ok, Comment, Malformed };
/// Parses one line (without or with trailing newline); `iface_out` receives the interface.
CanLogParse parse_can_log_line(const char* line, std::size_t n, CanFrame& out,
                               std::string* iface_out = nullptr);

// ---- local socket back-end: one UDP datagram per frame (docs/can.md) ----
//   0  4  magic "TCAN"
//   4  1  version (1)
//   5  1  flags: bit 0 extended, bit 1 rtr, bit 2 error frame
//   6  1  dlc (0..8)
//   7  1  reserved (0)
//   8  4  can id, uint32 little-endian
//  12  8  stamp_ns, int64 little-endian (sender's CLOCK_REALTIME)
//  20  8  data (bytes past dlc are 0)
inline constexpr std::size_t kCanDatagramBytes = 28;
std::size_t encode_can_datagram(const CanFrame& f, std::uint8_t* out);
enum class CanDatagramStatus { Ok, WrongSize, BadMagic, BadVersion, BadDlc };
CanDatagramStatus decode_can_datagram(const std::uint8_t* p, std::size_t n, CanFrame& out);
const char* to_string(CanDatagramStatus s);

/// The receiving end of the socket back-end (what a test ECU binds): 127.0.0.1 only.
class CanSocketReceiver {
 public:
  /// Binds 127.0.0.1:port (port 0 picks a free one; see port()). Throws CanOpenError.
  explicit CanSocketReceiver(std::uint16_t port);
  ~CanSocketReceiver();
  CanSocketReceiver(const CanSocketReceiver&) = delete;
  CanSocketReceiver& operator=(const CanSocketReceiver&) = delete;
  /// 1 frame, 0 timeout, -1 error; malformed datagrams are counted and skipped.
  [[nodiscard]] int receive(CanFrame& out, std::int64_t timeout_ns);
  /// Sends `f` back to the sender of the last frame received (what a controller reports to
  /// the bus's user: error frames). 1 sent, -1 error or nobody heard yet.
  [[nodiscard]] int send_back(const CanFrame& f);
  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] std::uint64_t malformed() const { return malformed_; }
  /// Host receive time of the last frame (CLOCK_MONOTONIC, ns).
  [[nodiscard]] std::int64_t last_arrival_ns() const { return last_arrival_ns_; }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
  /// Sender of the last frame (127.0.0.1), 0 none yet; send_back may run on another thread.
  std::atomic<std::uint16_t> peer_port_{0};
  std::uint64_t malformed_ = 0;
  std::int64_t last_arrival_ns_ = 0;
};

}  // namespace terraind::hal
