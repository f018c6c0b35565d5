// libgpiod v1 (1.6) back-end: lines found by name on one chip (gpiod_chip_find_line), the
// e-stop as an input, system-OK as an output requested low, the ground-speed pulse line with
// both-edge events that are drained without blocking on each poll.
#include <gpiod.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "terraind/hal/gpio.hpp"

namespace terraind::hal {

namespace {

class GpiodGpio final : public VehicleGpio {
 public:
  explicit GpiodGpio(const GpioOptions& opt) : opt_(opt) {
    chip_ = ::gpiod_chip_open_lookup(opt.chip.c_str());
    if (chip_ == nullptr) {
      throw GpioOpenError("gpio gpiod: cannot open chip '" + opt.chip + "': " + std::strerror(errno));
    }
    try {
      if (!opt.estop_line.empty()) {
        estop_ = find(opt.estop_line, "e-stop");
        if (::gpiod_line_request_input(estop_, opt.consumer.c_str()) < 0) fail_request(opt.estop_line);
      }
      if (!opt.system_ok_line.empty()) {
        ok_ = find(opt.system_ok_line, "system-OK");
        const int off = opt.system_ok_active_low ? 1 : 0;
        if (::gpiod_line_request_output(ok_, opt.consumer.c_str(), off) < 0) fail_request(opt.system_ok_line);
      }
      if (!opt.speed_pulse_line.empty()) {
        pulse_ = find(opt.speed_pulse_line, "ground-speed pulse");
        if (::gpiod_line_request_both_edges_events(pulse_, opt.consumer.c_str()) < 0) {
          fail_request(opt.speed_pulse_line);
        }
      }
    } catch (...) {
      release();
      throw;
    }
  }
  ~GpiodGpio() override {
    set_system_ok(false);
    release();
  }
  GpiodGpio(const GpiodGpio&) = delete;
  GpiodGpio& operator=(const GpiodGpio&) = delete;

  int read_estop() override {
    if (estop_ == nullptr) return 0;
    ++stats_.estop_reads;
    const int v = ::gpiod_line_get_value(estop_);
    if (v < 0) {
      ++stats_.read_errors;
      return -1;
    }
    return (v == 1) != opt_.estop_active_low ? 1 : 0;
  }

  bool set_system_ok(bool ok) override {
    if (ok_ == nullptr) return true;
    if (::gpiod_line_set_value(ok_, (ok != opt_.system_ok_active_low) ? 1 : 0) < 0) {
      ++stats_.write_errors;
      return false;
    }
    return true;
  }

  std::uint64_t poll_speed_pulses() override {
    if (pulse_ == nullptr) return 0;
    const timespec zero{0, 0};
    std::array<gpiod_line_event, 16> ev{};
    for (int guard = 0; guard < 64; ++guard) {
      const int r = ::gpiod_line_event_wait(pulse_, &zero);
      if (r <= 0) {
        if (r < 0) ++stats_.read_errors;
        break;
      }
      const int n = ::gpiod_line_event_read_multiple(pulse_, ev.data(), static_cast<unsigned>(ev.size()));
      if (n < 0) {
        ++stats_.read_errors;
        break;
      }
      stats_.pulse_edges += static_cast<std::uint64_t>(n);
    }
    return stats_.pulse_edges;
  }

  const GpioStats& stats() const override { return stats_; }
  std::string name() const override { return "gpiod:" + opt_.chip; }

 private:
  gpiod_line* find(const std::string& line, const char* role) {
    gpiod_line* l = ::gpiod_chip_find_line(chip_, line.c_str());
    if (l == nullptr) {
      throw GpioOpenError(std::string("gpio gpiod: no ") + role + " line named '" + line +
                          "' on chip '" + opt_.chip + "' (see `gpioinfo " + opt_.chip + "`)");
    }
    return l;
  }
  [[noreturn]] void fail_request(const std::string& line) {
    throw GpioOpenError("gpio gpiod: cannot request line '" + line + "' on '" + opt_.chip +
                        "': " + std::strerror(errno) + " (in use by another consumer?)");
  }
  void release() {
    for (gpiod_line** l : {&estop_, &ok_, &pulse_}) {
      if (*l != nullptr) ::gpiod_line_release(*l);
      *l = nullptr;
    }
    if (chip_ != nullptr) ::gpiod_chip_close(chip_);
    chip_ = nullptr;
  }

  GpioOptions opt_;
  gpiod_chip* chip_ = nullptr;
  gpiod_line* estop_ = nullptr;
  gpiod_line* ok_ = nullptr;
  gpiod_line* pulse_ = nullptr;
  GpioStats stats_;
};

}  // namespace

std::unique_ptr<VehicleGpio> open_gpiod(const GpioOptions& opt) {
  return std::make_unique<GpiodGpio>(opt);
}

}  // namespace terraind::hal
