// Wiring from grid to wheels (planner:, can:, gpio:, safety: sections): the planner, the safety
// controller, the CAN bus and the GPIO lines built at start-up from the configuration, and the
// calls the daemon makes per scan and per command period.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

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

/// The planner as the daemon runs it: goal from planner.goal, the last command's steering and
/// speed band fed back (smoothness, one band change per plan), fault injection
/// (planner.inject_delay_ms). Allocates at construction only.
class PlannerRunner {
 public:
  PlannerRunner(const config::Config& c, const GridGeometry& grid);
  const planner::PlanResult& plan(const LabelGrid& grid);
  [[nodiscard]] const planner::Planner& planner() const { return planner_; }
  [[nodiscard]] const planner::PlanResult& last() const { return plan_; }
  [[nodiscard]] double last_plan_ms() const { return plan_ms_; }  ///< CPU time

 private:
  planner::Planner planner_;
  planner::Goal goal_;
  planner::PlanResult plan_;
  double plan_ms_ = 0.0;
  double inject_delay_ms_ = 0.0;
  double last_steering_deg_ = 0.0;
  int band_ = 0;
};

/// Safety controller + bus + GPIO lines (can:, gpio:, safety:). Construction opens the bus
/// and the lines (throws hal::CanOpenError / hal::GpioOpenError naming what failed).
///
/// Per scan:   send(now, stamp, last_packet, plan)  -- DriveCommand + Status, at once
/// Otherwise:  idle(now) from a timer a few times per period: once no scan has been sent for
///             1.5 command periods it sends (stop) frames every period, so the vehicle never
///             sees silence while terraind runs.
class CommandLink {
 public:
  /// `backend_override` / `log_override` replace can.backend / can.log_path (replay writes
  /// commands.log in --out).
  explicit CommandLink(const config::Config& c, const std::string& backend_override = {},
                       const std::filesystem::path& log_override = {});
  ~CommandLink();
  CommandLink(const CommandLink&) = delete;
  CommandLink& operator=(const CommandLink&) = delete;

  /// `now_ns`: the safety clock (CLOCK_MONOTONIC live, the capture clock in replay);
  /// `stamp_ns`: frame stamp (0 = the bus's wall clock); the deadline counts from
  /// `last_packet_ns` to `done_ns` (both CLOCK_MONOTONIC).
  const vehicle::ControllerOutput& send(std::int64_t now_ns, std::int64_t stamp_ns,
                                        std::int64_t last_packet_ns, std::int64_t done_ns,
                                        const vehicle::PlanCommand& plan);
  /// Timer path; true when it sent frames.
  bool idle(std::int64_t now_ns);
  void shutdown(std::int64_t now_ns, std::int64_t stamp_ns = 0);

  [[nodiscard]] std::int64_t period_ns() const { return period_ns_; }
  [[nodiscard]] const hal::CanBus& bus() const { return *bus_; }
  [[nodiscard]] const hal::VehicleLink& link() const { return *link_; }
  [[nodiscard]] const vehicle::ControllerOutput& last() const { return controller_.last(); }

 private:
  vehicle::VehicleController controller_;
  std::unique_ptr<hal::CanBus> bus_;
  std::unique_ptr<hal::VehicleGpio> gpio_;
  std::unique_ptr<hal::VehicleLink> link_;
  std::int64_t deadline_ns_;
  std::int64_t period_ns_;
  std::int64_t last_scan_tx_ns_ = 0;
  std::int64_t last_tx_ns_ = 0;
};

}  // namespace terraind::setup
