// threads:, pipeline:, status:, log: sections, and the cross-section checks.
#include <cmath>
#include <sstream>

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
    // The deadline must not exceed the sensor's scan period (DESIGN.md): 60 / rpm seconds,
    // rounded up to whole ms so the 67 ms default fits the HDL-64E's 15 Hz (66.7 ms). The lidar
    // section is parsed first, so lidar.rpm is known here and the message can name the line.
    const double period_ms = 60000.0 / c.lidar.rpm;
    if (p.deadline_ms > std::ceil(period_ms)) {
      std::ostringstream o;
      o << p.deadline_ms << " ms exceeds the scan period of " << period_ms
        << " ms (lidar.rpm " << c.lidar.rpm << ")";
      r.require(false, "deadline_ms", o.str());
    }
    r.get("packet_ring_slots", p.packet_ring_slots, 16, 1 << 20);
    r.get("max_backlog_scans", p.max_backlog_scans, 1, 64);
    MapReader b = r.sub("stage_budget");
    b.get("decode_ms", p.stage_budget.decode_ms, 0.0, 1000.0);
    b.get("assemble_ms", p.stage_budget.assemble_ms, 0.0, 1000.0);
    b.get("classify_ms", p.stage_budget.classify_ms, 0.0, 1000.0);
    b.get("plan_ms", p.stage_budget.plan_ms, 0.0, 1000.0);
    b.get("command_ms", p.stage_budget.command_ms, 0.0, 1000.0);
    b.finish();
    r.finish();
  }
  {
    MapReader r = root.sub("status");
    r.get_endpoint("address", c.status.address, true);
    r.get_endpoint("grid_publish_address", c.status.grid_publish_address, true);
    r.get("period_s", c.status.period_s, 0.01, 60.0);
    r.get("client_timeout_s", c.status.client_timeout_s, 0.05, 300.0);
    r.get("max_clients", c.status.max_clients, 1, 1024);
    r.finish();
  }
  {
    MapReader r = root.sub("log");
    r.get_enum("level", c.log.level, {"trace", "debug", "info", "warn", "error", "off"});
    r.get("ring_slots", c.log.ring_slots, 16, 1 << 16);
    r.finish();
  }
}

void validate(const Context& /*ctx*/, const Config& /*c*/) {
  // Cross-section checks that need every section; the deadline check lives in parse_daemon
  // so that its message can name the line.
}

}  // namespace terraind::config::detail
