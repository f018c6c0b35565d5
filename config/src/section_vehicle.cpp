// planner:, can:, gpio:, safety: sections.
#include "reader.hpp"
#include "terraind/pipeline/planner/goal.hpp"

namespace terraind::config::detail {

void parse_vehicle(MapReader& root, Config& c) {
  {
    MapReader r = root.sub("planner");
    auto& p = c.planner;
    r.get("wheelbase_m", p.wheelbase_m, 0.1, 10.0);
    r.get("width_m", p.width_m, 0.1, 5.0);
    r.get("length_m", p.length_m, 0.1, 20.0);
    r.get("max_steering_deg", p.max_steering_deg, 1.0, 60.0);
    r.get("safety_distance_m", p.safety_distance_m, 0.0, 5.0);
    r.get("templates_per_band", p.templates_per_band, 3, 101);
    r.require(p.templates_per_band % 2 == 1, "templates_per_band",
              "must be odd (one template drives straight ahead, the others pair left and right)");
    if (r.get("goal", p.goal)) {
      planner::Goal g;
      std::string err;
      if (!planner::parse_goal(p.goal, g, err)) r.fail("goal", err);
    }
    r.get("slow_speed_mps", p.slow_speed_mps, 0.1, 50.0);
    r.get("medium_speed_mps", p.medium_speed_mps, 0.1, 50.0);
    r.get("fast_speed_mps", p.fast_speed_mps, 0.1, 50.0);
    r.get("slow_length_m", p.slow_length_m, 1.0, 50.0);
    r.get("medium_length_m", p.medium_length_m, 1.0, 50.0);
    r.get("fast_length_m", p.fast_length_m, 1.0, 50.0);
    r.get("max_lateral_accel_mps2", p.max_lateral_accel_mps2, 0.1, 20.0);
    r.get("heading_bins", p.heading_bins, 8, 360);
    r.get("chain_candidates", p.chain_candidates, 1, 1000);
    r.get("cost_street", p.cost_street, 0.01, 1000.0);
    r.get("cost_rough", p.cost_rough, 0.01, 1000.0);
    r.get("cost_unknown", p.cost_unknown, 0.01, 1000.0);
    r.get("max_unknown_share", p.max_unknown_share, 0.0, 1.0);
    r.get("smoothness_per_deg", p.smoothness_per_deg, 0.0, 100.0);
    r.get("band_penalty", p.band_penalty, 0.0, 1000.0);
    r.get("inject_delay_ms", p.inject_delay_ms, 0.0, 10000.0);
    r.get("avoid_moving", p.avoid_moving);
    r.get("moving_horizon_s", p.moving_horizon_s, 0.0, 30.0);
    r.get("moving_time_margin_s", p.moving_time_margin_s, 0.0, 10.0);
    r.get("moving_sigmas", p.moving_sigmas, 0.0, 10.0);
    r.get("moving_clearance_m", p.moving_clearance_m, 0.0, 20.0);
    r.get("moving_clearance_cost", p.moving_clearance_cost, 0.0, 1000.0);
    r.require(p.slow_speed_mps < p.medium_speed_mps, "medium_speed_mps", "must exceed slow_speed_mps");
    r.require(p.medium_speed_mps < p.fast_speed_mps, "fast_speed_mps", "must exceed medium_speed_mps");
    r.require(p.cost_street <= p.cost_rough, "cost_rough", "must not be below cost_street");
    r.require(p.cost_rough <= p.cost_unknown, "cost_unknown", "must not be below cost_rough");
    r.finish();
  }
  {
    MapReader r = root.sub("can");
    auto& k = c.can;
    r.get_enum("backend", k.backend, {"socketcan", "log", "socket"});
    r.get("interface", k.interface);
    r.get_path("log_path", k.log_path);
    r.get_endpoint("socket_address", k.socket_address, false, true);
    r.get("drive_command_id", k.drive_command_id, 0, 0x7FF);
    r.get("status_id", k.status_id, 0, 0x7FF);
    r.get("drive_command_data_id", k.drive_command_data_id, -1, 0xFFFF);
    r.get("status_data_id", k.status_data_id, -1, 0xFFFF);
    r.get("period_ms", k.period_ms, 0.0, 1000.0);
    r.require(k.period_ms == 0.0 || k.period_ms >= 5.0, "period_ms", "expected 0 (the scan period) or 5-1000");
    r.require(k.drive_command_id != k.status_id, "status_id", "must differ from drive_command_id");
    r.require(k.backend != "log" || !k.log_path.empty(), "log_path", "required with backend: log");
    if (k.interface.empty()) r.fail("interface", "must not be empty");
    if (k.backend == "socket") {
      const auto colon = k.socket_address.rfind(':');
      const std::string host = k.socket_address.substr(0, colon);
      if (host != "127.0.0.1" && host != "localhost") {
        r.fail("socket_address", "must be on 127.0.0.1 (the socket back-end is for local test ECUs)");
      }
    }
    r.finish();
  }
  {
    MapReader r = root.sub("gpio");
    auto& g = c.gpio;
    r.get_enum("backend", g.backend, {"gpiod", "file", "none"});
    r.get("chip", g.chip);
    r.get("estop_line", g.estop_line);
    r.get("system_ok_line", g.system_ok_line);
    r.get("speed_pulse_line", g.speed_pulse_line);
    r.get_path("file_dir", g.file_dir);
    r.get("estop_active_low", g.estop_active_low);
    r.get("system_ok_active_low", g.system_ok_active_low);
    r.require(!(g.backend == "file" && g.file_dir.empty()), "file_dir", "required with backend: file");
    r.require(!(g.backend == "gpiod" && g.chip.empty()), "chip", "required with backend: gpiod");
    r.finish();
  }
  {
    MapReader r = root.sub("safety");
    auto& s = c.safety;
    r.get("lidar_timeout_s", s.lidar_timeout_s, 0.01, 60.0);
    r.get("plan_timeout_s", s.plan_timeout_s, 0.01, 60.0);
    r.get("max_consecutive_misses", s.max_consecutive_misses, 1, 1000);
    r.get("resume_after_s", s.resume_after_s, 0.0, 600.0);
    r.finish();
  }
}

}  // namespace terraind::config::detail
