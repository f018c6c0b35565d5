#include "terraind/daemon/vehicle_setup.hpp"

#include <time.h>

#include <cmath>
#include <stdexcept>

namespace terraind::setup {

namespace {
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
}  // namespace

planner::PlannerParams planner_params(const config::Config& c) {
  const auto& p = c.planner;
  planner::PlannerParams k;
  k.templates.robot = {p.wheelbase_m, p.width_m, p.length_m, p.max_steering_deg, p.safety_distance_m};
  k.templates.bands = {{{p.slow_speed_mps, p.slow_length_m},
                        {p.medium_speed_mps, p.medium_length_m},
                        {p.fast_speed_mps, p.fast_length_m}}};
  k.templates.templates_per_band = p.templates_per_band;
  k.templates.max_lateral_accel_mps2 = p.max_lateral_accel_mps2;
  k.templates.heading_bins = p.heading_bins;
  k.cost_street = p.cost_street;
  k.cost_rough = p.cost_rough;
  k.cost_unknown = p.cost_unknown;
  k.smoothness_per_deg = p.smoothness_per_deg;
  k.band_penalty = p.band_penalty;
  k.chain_candidates = p.chain_candidates;
  return k;
}

planner::Goal planner_goal(const config::Config& c) {
  planner::Goal g;
  std::string err;
  if (!planner::parse_goal(c.planner.goal, g, err)) {
    throw config::ConfigError(c.file.string() + ": key 'planner.goal': " + err);
  }
  return g;
}

vehicle::ControllerParams controller_params(const config::Config& c) {
  vehicle::ControllerParams k;
  k.safety.lidar_timeout_s = c.safety.lidar_timeout_s;
  k.safety.plan_timeout_s = c.safety.plan_timeout_s;
  k.safety.max_consecutive_misses = c.safety.max_consecutive_misses;
  k.safety.resume_after_s = c.safety.resume_after_s;
  k.drive_data_id = static_cast<std::uint16_t>(
      c.can.drive_command_data_id >= 0 ? static_cast<std::uint32_t>(c.can.drive_command_data_id)
                                       : c.can.drive_command_id);
  k.status_data_id = static_cast<std::uint16_t>(
      c.can.status_data_id >= 0 ? static_cast<std::uint32_t>(c.can.status_data_id) : c.can.status_id);
  return k;
}

hal::CanBusOptions can_options(const config::Config& c) {
  return {c.can.backend, c.can.interface, c.can.log_path, c.can.socket_address};
}

hal::GpioOptions gpio_options(const config::Config& c) {
  hal::GpioOptions g;
  g.backend = c.gpio.backend;
  g.chip = c.gpio.chip;
  g.estop_line = c.gpio.estop_line;
  g.system_ok_line = c.gpio.system_ok_line;
  g.speed_pulse_line = c.gpio.speed_pulse_line;
  g.file_dir = c.gpio.file_dir;
  g.estop_active_low = c.gpio.estop_active_low;
  g.system_ok_active_low = c.gpio.system_ok_active_low;
  return g;
}

std::int64_t command_period_ns(const config::Config& c) {
  const double ms = c.can.period_ms > 0.0 ? c.can.period_ms : 60000.0 / c.lidar.rpm;
  return static_cast<std::int64_t>(std::llround(ms * 1e6));
}

PlannerRunner::PlannerRunner(const config::Config& c, const GridGeometry& grid)
    : planner_(planner_params(c), grid), goal_(planner_goal(c)), inject_delay_ms_(c.planner.inject_delay_ms) {}

const planner::PlanResult& PlannerRunner::plan(const LabelGrid& grid) {
  const double t0 = thread_cpu_ms();
  const auto w0 = std::chrono::steady_clock::now();
  planner::PlanRequest req;
  req.goal = goal_;
  req.last_steering_deg = last_steering_deg_;
  req.current_band = band_;
  planner_.plan(grid, req, plan_);
  if (plan_.ok) {
    last_steering_deg_ = plan_.steering_deg;
    band_ = plan_.band;
  } else {
    band_ = 0;  // stopping: start again in the slowest band
  }
  if (inject_delay_ms_ > 0.0) {
    // Fault injection (planner.inject_delay_ms): burn time as an overrunning planner would.
    const auto until = w0 + std::chrono::microseconds(static_cast<std::int64_t>(inject_delay_ms_ * 1e3));
    while (std::chrono::steady_clock::now() < until) {
    }
  }
  plan_ms_ = thread_cpu_ms() - t0;
  return plan_;
}

CommandLink::CommandLink(const config::Config& c, const std::string& backend_override,
                         const std::filesystem::path& log_override)
    : controller_(controller_params(c)),
      deadline_ns_(static_cast<std::int64_t>(std::llround(c.pipeline.deadline_ms * 1e6))),
      period_ns_(command_period_ns(c)) {
  hal::CanBusOptions o = can_options(c);
  if (!backend_override.empty()) o.backend = backend_override;
  if (!log_override.empty()) o.log_path = log_override;
  bus_ = hal::open_can_bus(o);
  gpio_ = hal::open_gpio(gpio_options(c));
  link_ = std::make_unique<hal::VehicleLink>(*bus_, gpio_.get(), controller_, c.can.drive_command_id,
                                             c.can.status_id);
}

CommandLink::~CommandLink() = default;

const vehicle::ControllerOutput& CommandLink::send(std::int64_t now_ns, std::int64_t stamp_ns,
                                                   std::int64_t last_packet_ns, std::int64_t done_ns,
                                                   const vehicle::PlanCommand& plan) {
  controller_.on_scan(now_ns);
  controller_.on_plan(now_ns, plan, done_ns - last_packet_ns > deadline_ns_);
  last_scan_tx_ns_ = now_ns;
  last_tx_ns_ = now_ns;
  return link_->tick(now_ns, stamp_ns);
}

bool CommandLink::idle(std::int64_t now_ns) {
  // 1.5 periods without a scan frame before the timer takes over, so a scan that is merely
  // late does not get a timer frame squeezed in just before it.
  if (now_ns - last_scan_tx_ns_ < period_ns_ + period_ns_ / 2) return false;
  if (now_ns - last_tx_ns_ < period_ns_) return false;
  // keep the timer frames on a fixed grid rather than drifting with the wake-ups
  last_tx_ns_ = (last_tx_ns_ == last_scan_tx_ns_ || now_ns - last_tx_ns_ > 2 * period_ns_)
                    ? now_ns
                    : last_tx_ns_ + period_ns_;
  (void)link_->tick(now_ns, 0);
  return true;
}

void CommandLink::shutdown(std::int64_t now_ns, std::int64_t stamp_ns) { link_->shutdown(now_ns, stamp_ns); }

}  // namespace terraind::setup
