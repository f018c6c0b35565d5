// lidar: section.
#include "reader.hpp"

namespace terraind::config::detail {

void parse_lidar(MapReader& root, Config& c) {
  MapReader r = root.sub("lidar");
  auto& l = c.lidar;
  r.get_enum("sensor", l.sensor, {"auto", "hdl64e", "hdl32e", "vlp16"});
  r.get_path("calibration", l.calibration);
  r.get_ipv4("address", l.address, false);
  r.get("port", l.port);
  r.get("position_port", l.position_port);
  r.get_ipv4("source_address", l.source_address, true);
  r.get("rcvbuf_bytes", l.rcvbuf_bytes, 65536, 1 << 30);
  r.get("reorder_hold_us", l.reorder_hold_us, 0U, 100000U);
  r.get("cut_angle_deg", l.cut_angle_deg, 0.0, 360.0);
  r.get("max_packet_gap_ms", l.max_packet_gap_ms, 1.0, 10000.0);
  r.get("rpm", l.rpm, 300.0, 1200.0);
  r.get("min_range_m", l.min_range_m, 0.0, 10.0);
  r.get("max_range_m", l.max_range_m, 1.0, 300.0);
  r.get_enum("hdl64_return_mode", l.hdl64_return_mode, {"auto", "strongest", "last", "dual"});
  r.get("max_scan_points", l.max_scan_points, 0U, 1U << 19);
  MapReader m = r.sub("mount");
  m.get("x_m", l.mount.x_m, -20.0, 20.0);
  m.get("y_m", l.mount.y_m, -20.0, 20.0);
  m.get("z_m", l.mount.z_m, -5.0, 10.0);
  m.get("roll_deg", l.mount.roll_deg, -180.0, 180.0);
  m.get("pitch_deg", l.mount.pitch_deg, -90.0, 90.0);
  m.get("yaw_deg", l.mount.yaw_deg, -180.0, 180.0);
  m.finish();
  parse_self_filter(r, l.self_filter);
  r.require(l.min_range_m < l.max_range_m, "min_range_m", "must be below max_range_m");
  r.require(l.position_port == 0 || l.position_port != l.port, "position_port",
            "must differ from port (0 turns the position packets off)");
  r.finish();
}

}  // namespace terraind::config::detail
