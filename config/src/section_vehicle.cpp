// planner:, can:, gpio:, safety: sections.
#include "reader.hpp"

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
    r.get("goal", p.goal);
    r.finish();
  }
  {
    MapReader r = root.sub("can");
    auto& k = c.can;
    r.get_enum("backend", k.backend, {"socketcan", "log", "socket"});
    r.get("interface", k.interface);
    r.get_path("log_path", k.log_path);
    r.get_endpoint("socket_address", k.socket_address, false);
    r.get("drive_command_id", k.drive_command_id, 0, 0x7FF);
    r.get("status_id", k.status_id, 0, 0x7FF);
    if (k.drive_command_id == k.status_id) r.fail("status_id", "must differ from drive_command_id");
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
    if (g.backend == "file" && g.file_dir.empty()) r.fail("file_dir", "required with backend: file");
    r.finish();
  }
  {
    MapReader r = root.sub("safety");
    auto& s = c.safety;
    r.get("lidar_timeout_s", s.lidar_timeout_s, 0.01, 60.0);
    r.get("max_consecutive_misses", s.max_consecutive_misses, 1, 1000);
    r.get("resume_after_s", s.resume_after_s, 0.0, 600.0);
    r.finish();
  }
}

}  // namespace terraind::config::detail
