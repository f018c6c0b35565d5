// Wiring from grid to wheels (planner:, can:, gpio:, safety: sections): the planner, the safety
// controller, the CAN bus and the GPIO lines built at start-up from the configuration, and the
// calls the daemon makes per scan and per command period.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>

#include "terraind/config/config.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/gpio.hpp"
#include "terraind/hal/vehicle_link.hpp"
#include "terraind/pipeline/planner/planner.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"

namespace terraind::setup {

planner::PlannerParams planner_params(const config::Config& c);
planner::Goal planner_goal(const config::Config& c);  ///< throws ConfigError on a bad goal
vehicle::ControllerParams controller_params(const config::Config& c);
hal::CanBusOptions can_options(const config::Config& c);
hal::GpioOptions gpio_options(const config::Config& c);
/// The command period: can.period_ms, or the scan period 60 / lidar.rpm.
std::int64_t command_period_ns(const config::Config& c);

/// Planner + controller + bus + GPIO. Construction opens the bus and the lines (throws
/// hal::CanOpenError / hal::GpioOpenError naming what failed) and allocates everything;
/// the per-scan calls do not allocate.
///
/// Per scan (perception thread):  scan_arrived(t); plan(grid); command(t, stamp, last_packet)
/// Per period without a scan (timer, same thread or under the same lock): if (due(t)) tick(t)
class VehicleStack {
 public:
  VehicleStack(const config::Config& c, const GridGeometry& grid);
  ~VehicleStack();
  VehicleStack(const VehicleStack&) = delete;
  VehicleStack& operator=(const VehicleStack&) = delete;

  /// A complete scan arrived (`now_ns`: CLOCK_MONOTONIC or the replay clock).
  void scan_arrived(std::int64_t now_ns);
  /// Plans on the classified grid; its CPU time is measured and sent in Status.
  const planner::PlanResult& plan(const LabelGrid& grid);
  /// Sends this scan's command. The deadline counts from `last_packet_ns` (the scan's last
  /// packet) to now; misses feed the safety rule.
  const vehicle::ControllerOutput& command(std::int64_t now_ns, std::int64_t stamp_ns,
                                           std::int64_t last_packet_ns);
  /// The timer path: true when a command period has passed since the last frame.
  [[nodiscard]] bool due(std::int64_t now_ns) const { return now_ns - last_tx_ns_ >= period_ns_; }
  const vehicle::ControllerOutput& tick(std::int64_t now_ns, std::int64_t stamp_ns);
  /// Final stop frame and system-OK low.
  void shutdown(std::int64_t now_ns, std::int64_t stamp_ns);

  [[nodiscard]] std::int64_t period_ns() const { return period_ns_; }
  [[nodiscard]] const planner::Planner& planner() const { return planner_; }
  [[nodiscard]] const planner::PlanResult& last_plan() const { return plan_; }
  [[nodiscard]] const hal::CanBus& bus() const { return *bus_; }
  [[nodiscard]] const hal::VehicleLink& link() const { return *link_; }
  [[nodiscard]] double last_plan_ms() const { return plan_ms_; }

 private:
  planner::Planner planner_;
  planner::Goal goal_;
  vehicle::VehicleController controller_;
  std::unique_ptr<hal::CanBus> bus_;
  std::unique_ptr<hal::VehicleGpio> gpio_;
  std::unique_ptr<hal::VehicleLink> link_;
  planner::PlanResult plan_;
  double plan_ms_ = 0.0;
  double inject_delay_ms_ = 0.0;
  std::int64_t deadline_ns_;
  std::int64_t period_ns_;
  std::int64_t last_tx_ns_ = 0;
};

}  // namespace terraind::setup
