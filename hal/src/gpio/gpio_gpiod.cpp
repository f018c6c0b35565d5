// libgpiod v1 (1.6) back-end: lines found by name on one chip (gpiod_chip_find_line), the
// e-stop as an input, system-OK as an output requested low, the ground-speed pulse line with
// both-edge events counted by a thread of its own.
//
// Why a thread: the v1 line-event interface (GPIO_GET_LINEEVENT_IOCTL, which libgpiod 1.6
// uses) keeps 16 events per line in the kernel and drops newer ones without a trace. Drained
// once per command tick (50-100 ms) that caps the count at 160-320 edges a second, where a
// ground-speed radar gives hundreds of pulses a second. The counting thread blocks in
// gpiod_line_event_wait and drains the queue as the edges come, so the kernel's 16 need only
// last the thread's wake-up latency; a read that comes back with all 16 may have lost edges
// behind them and is counted (GpioStats::pulse_queue_full).
#include <gpiod.h>
#include <pthread.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <thread>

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
        counter_ = std::thread([this] { count_edges(); });
      }
    } catch (...) {
      release();
      throw;
    }
  }
  ~GpiodGpio() override {
    set_system_ok(false);
    stop_.store(true, std::memory_order_relaxed);
    if (counter_.joinable()) counter_.join();  // it wakes within kWaitNs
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
    stats_.pulse_edges = edges_.load(std::memory_order_relaxed);
    stats_.pulse_queue_full = queue_full_.load(std::memory_order_relaxed);
    stats_.pulse_read_errors = pulse_errors_.load(std::memory_order_relaxed);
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
  /// The counting thread: blocks for the pulse line's events and adds them up.
  void count_edges() {
    (void)::pthread_setname_np(::pthread_self(), "terraind-pulse");
    constexpr long kWaitNs = 100'000'000;  // how soon a stop is seen
    const timespec wait{0, kWaitNs};
    std::array<gpiod_line_event, kKernelEventQueue> ev{};
    while (!stop_.load(std::memory_order_relaxed)) {
      const int r = ::gpiod_line_event_wait(pulse_, &wait);
      if (r == 0) continue;
      const int n = r > 0 ? ::gpiod_line_event_read_multiple(pulse_, ev.data(), static_cast<unsigned>(ev.size())) : -1;
      if (n < 0) {
        if (errno == EINTR) continue;
        pulse_errors_.fetch_add(1, std::memory_order_relaxed);
        const timespec pause{0, 10'000'000};  // a failing line: do not spin on it
        ::nanosleep(&pause, nullptr);
        continue;
      }
      edges_.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
      if (static_cast<std::size_t>(n) == ev.size()) queue_full_.fetch_add(1, std::memory_order_relaxed);
    }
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
  /// Events the kernel holds per line in the v1 interface (its kfifo of struct gpioevent_data).
  static constexpr std::size_t kKernelEventQueue = 16;
  std::thread counter_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> edges_{0};        ///< written by the counting thread alone
  std::atomic<std::uint64_t> queue_full_{0};   ///< reads that returned the whole kernel queue
  std::atomic<std::uint64_t> pulse_errors_{0}; ///< failed waits / reads on the pulse line
};

}  // namespace

std::unique_ptr<VehicleGpio> open_gpiod(const GpioOptions& opt) {
  return std::make_unique<GpiodGpio>(opt);
}

}  // namespace terraind::hal
