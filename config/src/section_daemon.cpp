// threads:, pipeline:, status:, log: sections, and the cross-section checks.
#include <cmath>

#include "reader.hpp"

namespace terraind::config::detail {

void parse_daemon(MapReader& root, Config& c) {
  {
    MapReader r = root.sub("threads");
    auto& t = c.threads;
    r.get("mlockall", t.mlockall);
    r.get("rx_priority", t.rx_priority, 0, 99);
    r.get("perception_priority", t.perception_priority, 0, 99);
    r.get("rx_cpus", t.rx_cpus, 0, 1023);
    r.get("perception_cpus", t.perception_cpus, 0, 1023);
    r.finish();
  }
  {
    MapReader r = root.sub("pipeline");
    auto& p = c.pipeline;
    r.get("deadline_ms", p.deadline_ms, 1.0, 1000.0);
    r.get("packet_ring_slots", p.packet_ring_slots, 16, 1 << 20);
    r.get("scan_ring_slots", p.scan_ring_slots, 1, 64);
    r.finish();
  }
  {
    MapReader r = root.sub("status");
    r.get_endpoint("address", c.status.address, true);
    r.get_endpoint("grid_publish_address", c.status.grid_publish_address, true);
    r.finish();
  }
  {
    MapReader r = root.sub("log");
    r.get_enum("level", c.log.level, {"trace", "debug", "info", "warn", "error", "off"});
    r.finish();
  }
}

void validate(const Context& ctx, const Config& c) {
  // The deadline must not exceed the sensor's scan period (DESIGN.md): 60 / rpm seconds.
  const double period_ms = 60000.0 / c.lidar.rpm;
  // Rounded up to whole ms: the 67 ms default fits the HDL-64E's 15 Hz (66.7 ms).
  if (c.pipeline.deadline_ms > std::ceil(period_ms)) {
    throw ConfigError(ctx.origin + ": key 'pipeline.deadline_ms': " +
                      std::to_string(c.pipeline.deadline_ms) +
                      " ms exceeds the scan period of " + std::to_string(period_ms) +
                      " ms at lidar.rpm " + std::to_string(c.lidar.rpm));
  }
}

}  // namespace terraind::config::detail
