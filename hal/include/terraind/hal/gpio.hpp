// Vehicle GPIO lines (DESIGN.md "GPIO"): e-stop input, system-OK output, optional ground-speed
// pulse input from a radar sensor. One interface, two back-ends: libgpiod v1 (Debian's 1.6;
// chip and lines by name) and a directory with one file per line holding 0 or 1 (tests, and
// machines without GPIO). No libgpiod types in this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

namespace terraind::hal {

struct GpioOptions {
  std::string backend = "none";        ///< gpiod | file | none
  std::string chip = "gpiochip0";      ///< gpiod: chip name, path or number
  std::string estop_line;              ///< line name; empty = no e-stop input
  std::string system_ok_line;          ///< line name; empty = no system-OK output
  std::string speed_pulse_line;        ///< line name; empty = no pulse input
  std::filesystem::path file_dir;      ///< file: directory with one file per line name
  bool estop_active_low = false;       ///< e-stop is active when the line reads 0
  bool system_ok_active_low = false;
  std::string consumer = "terraind";   ///< gpiod consumer label
};

struct GpioStats {
  std::uint64_t estop_reads = 0;
  std::uint64_t read_errors = 0;       ///< each one is reported as e-stop active (fail-safe)
  std::uint64_t write_errors = 0;
  std::uint64_t pulse_edges = 0;       ///< edges counted on the ground-speed line
  /// gpiod: reads of the pulse line that returned the kernel's whole queue (16 events): edges
  /// behind them may have been lost (the counting thread woke too late).
  std::uint64_t pulse_queue_full = 0;
  std::uint64_t pulse_read_errors = 0;  ///< gpiod: failed waits / reads of the pulse line
};

struct GpioOpenError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class VehicleGpio {
 public:
  virtual ~VehicleGpio() = default;
  /// 1 e-stop active, 0 released, -1 could not read (callers treat -1 as active). Without
  /// an e-stop line: 0.
  [[nodiscard]] virtual int read_estop() = 0;
  /// Sets the system-OK output (true = OK, driving). False when the write failed.
  virtual bool set_system_ok(bool ok) = 0;
  /// The edges counted on the pulse line so far (gpiod: by a counting thread of its own, as
  /// they come; file: the changes seen at each poll), and updates stats().
  virtual std::uint64_t poll_speed_pulses() = 0;
  [[nodiscard]] virtual const GpioStats& stats() const = 0;
  [[nodiscard]] virtual std::string name() const = 0;
};

/// Opens the back-end in `opt.backend` ("none" gives lines that read released and accept
/// writes). Throws GpioOpenError naming the chip / line / file that is wrong. The destructor
/// drops system-OK.
std::unique_ptr<VehicleGpio> open_gpio(const GpioOptions& opt);

}  // namespace terraind::hal
