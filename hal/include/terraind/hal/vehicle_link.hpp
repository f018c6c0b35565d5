// One command period on the vehicle side: read the e-stop and what the bus reported (error
// frames: bus-off or error-passive set the Status frame's bus-error reason), let the controller
// decide, send DriveCommand and Status, set system-OK. The daemon calls tick() after every plan and from a
// timer at the same period while no scans arrive, so stop frames keep flowing with fresh
// counters (never silence).
#pragma once

#include <cstdint>

#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/gpio.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"

namespace terraind::hal {

struct VehicleLinkStats {
  std::uint64_t ticks = 0;
  std::uint64_t drive_frames = 0;       ///< DriveCommand frames the bus accepted
  std::uint64_t stop_frames = 0;        ///< of those, mode stop or emergency stop
  std::uint64_t send_failures = 0;      ///< frames the bus refused (error or no space)
  std::uint64_t estop_read_errors = 0;  ///< taken as e-stop active
};

class VehicleLink {
 public:
  /// `gpio` may be null (no lines).
  VehicleLink(CanBus& bus, VehicleGpio* gpio, vehicle::VehicleController& controller,
              std::uint32_t drive_command_id = vehicle::kDefaultDriveCommandId,
              std::uint32_t status_id = vehicle::kDefaultStatusId);
  /// Drops system-OK.
  ~VehicleLink();
  VehicleLink(const VehicleLink&) = delete;
  VehicleLink& operator=(const VehicleLink&) = delete;

  /// `now_ns`: the safety clock (CLOCK_MONOTONIC or simulated); `stamp_ns`: the frame time
  /// stamp (CLOCK_REALTIME live, the scan's capture time in replay; 0 = the bus's own clock).
  const vehicle::ControllerOutput& tick(std::int64_t now_ns, std::int64_t stamp_ns = 0);
  /// Last words on shutdown: one stop frame with a fresh counter, system-OK low.
  void shutdown(std::int64_t now_ns, std::int64_t stamp_ns = 0);

  [[nodiscard]] const VehicleLinkStats& stats() const { return stats_; }
  /// The bus's counters as of the last tick: what it sent, and the error frames it reported
  /// (drained every tick).
  [[nodiscard]] const CanBusStats& bus_stats() const { return bus_.stats(); }
  /// The GPIO lines' counts as of the last tick; nullptr without GPIO.
  [[nodiscard]] const GpioStats* gpio_stats() const { return gpio_ != nullptr ? &gpio_->stats() : nullptr; }
  /// The ground-speed pulse line's edges counted so far and the tick (now_ns) that polled
  /// them last; false without GPIO or before the first tick.
  [[nodiscard]] bool speed_pulses(std::uint64_t& edges, std::int64_t& polled_ns) const {
    if (gpio_ == nullptr || pulse_polled_ns_ == 0) return false;
    edges = pulse_edges_;
    polled_ns = pulse_polled_ns_;
    return true;
  }

 private:
  void send(const vehicle::ControllerOutput& out, std::int64_t stamp_ns);
  CanBus& bus_;
  VehicleGpio* gpio_;
  vehicle::VehicleController& controller_;
  std::uint32_t drive_id_;
  std::uint32_t status_id_;
  VehicleLinkStats stats_;
  bool shut_down_ = false;
  std::uint64_t bus_trouble_seen_;  ///< bus_off + error_passive as of the last tick
  std::uint64_t pulse_edges_ = 0;
  std::int64_t pulse_polled_ns_ = 0;
};

}  // namespace terraind::hal
