// File GPIO back-end: `file_dir/<line name>` holds "0" or "1" (a trailing newline is fine).
// The e-stop and pulse inputs are read with pread on descriptors opened at start-up (so a test
// or operator can rewrite the file at any time); system-OK is written in place. A missing or
// unreadable input reads as an error, which the safety logic takes as e-stop active.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "terraind/hal/gpio.hpp"

namespace terraind::hal {

namespace {

class FileGpio final : public VehicleGpio {
 public:
  explicit FileGpio(const GpioOptions& opt) : opt_(opt) {
    std::error_code ec;
    if (opt.file_dir.empty() || !std::filesystem::is_directory(opt.file_dir, ec)) {
      throw GpioOpenError("gpio file: directory '" + opt.file_dir.string() + "' does not exist");
    }
    if (!opt.system_ok_line.empty()) {
      ok_path_ = opt.file_dir / opt.system_ok_line;
      ok_fd_ = ::open(ok_path_.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
      if (ok_fd_ < 0) {
        throw GpioOpenError("gpio file: cannot open system-OK line '" + ok_path_.string() +
                            "': " + std::strerror(errno));
      }
      set_system_ok(false);
    }
    if (!opt.estop_line.empty()) estop_path_ = opt.file_dir / opt.estop_line;
    if (!opt.speed_pulse_line.empty()) pulse_path_ = opt.file_dir / opt.speed_pulse_line;
    if (!opt.estop_line.empty()) {
      const auto& p = estop_path_;
      if (!std::filesystem::exists(p, ec)) {
        throw GpioOpenError("gpio file: e-stop line file '" + p.string() + "' does not exist");
      }
    }
  }
  ~FileGpio() override {
    if (ok_fd_ >= 0) {
      set_system_ok(false);
      ::close(ok_fd_);
    }
  }
  FileGpio(const FileGpio&) = delete;
  FileGpio& operator=(const FileGpio&) = delete;

  int read_estop() override {
    if (opt_.estop_line.empty()) return 0;
    ++stats_.estop_reads;
    const int v = read_line(estop_path_);
    if (v < 0) {
      ++stats_.read_errors;
      return -1;
    }
    return (v == 1) != opt_.estop_active_low ? 1 : 0;
  }

  bool set_system_ok(bool ok) override {
    if (ok_fd_ < 0) return true;
    const char c[2] = {(ok != opt_.system_ok_active_low) ? '1' : '0', '\n'};
    if (::pwrite(ok_fd_, c, 2, 0) != 2 || ::ftruncate(ok_fd_, 2) != 0) {
      ++stats_.write_errors;
      return false;
    }
    return true;
  }

  std::uint64_t poll_speed_pulses() override {
    if (opt_.speed_pulse_line.empty()) return 0;
    const int v = read_line(pulse_path_);
    if (v < 0) {
      ++stats_.read_errors;
    } else {
      if (last_pulse_ >= 0 && v != last_pulse_) ++stats_.pulse_edges;
      last_pulse_ = v;
    }
    return stats_.pulse_edges;
  }

  const GpioStats& stats() const override { return stats_; }
  std::string name() const override { return "file:" + opt_.file_dir.string(); }

 private:
  /// 0 or 1, -1 when the file is missing or holds something else. The file is opened per read
  /// because writers commonly replace it (write to a temporary, rename).
  static int read_line(const std::filesystem::path& p) {
    const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return -1;
    char c = 0;
    const ssize_t n = ::read(fd, &c, 1);
    ::close(fd);
    if (n != 1) return -1;
    if (c == '0') return 0;
    if (c == '1') return 1;
    return -1;
  }

  GpioOptions opt_;
  std::filesystem::path ok_path_;
  std::filesystem::path estop_path_;  ///< built once: no allocation per read
  std::filesystem::path pulse_path_;
  int ok_fd_ = -1;
  int last_pulse_ = -1;
  GpioStats stats_;
};

class NoGpio final : public VehicleGpio {
 public:
  int read_estop() override { return 0; }
  bool set_system_ok(bool) override { return true; }
  std::uint64_t poll_speed_pulses() override { return 0; }
  const GpioStats& stats() const override { return stats_; }
  std::string name() const override { return "none"; }

 private:
  GpioStats stats_;
};

}  // namespace

std::unique_ptr<VehicleGpio> open_gpiod(const GpioOptions& opt);  // gpio_gpiod.cpp

std::unique_ptr<VehicleGpio> open_gpio(const GpioOptions& opt) {
  if (opt.backend == "file") return std::make_unique<FileGpio>(opt);
  if (opt.backend == "gpiod") return open_gpiod(opt);
  if (opt.backend == "none") return std::make_unique<NoGpio>();
  throw GpioOpenError("gpio: unknown backend '" + opt.backend + "' (expected gpiod, file or none)");
}

}  // namespace terraind::hal
