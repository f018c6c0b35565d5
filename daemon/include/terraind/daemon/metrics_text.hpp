// Renders PipelineMetrics as Prometheus text (/metrics) and as JSON (metrics.json, the status
// page). Telemetry thread only: these allocate.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "terraind/daemon/stages.hpp"
#include "terraind/pipeline/stage_metrics.hpp"

namespace terraind::daemon {

/// A ring's name and fill ratio, for terraind_ring_fill_ratio{ring=...}.
struct RingFill {
  std::string name;
  double ratio = 0.0;
};

/// Prometheus text exposition format 0.0.4. Names (DESIGN.md "Status and metrics"):
/// terraind_packets_received_total, terraind_packets_dropped_total{reason},
/// terraind_scans_total, terraind_scans_dropped_total, terraind_deadline_misses_total{stage},
/// terraind_stage_seconds{stage,quantile} (wall time), terraind_ring_fill_ratio{ring};
/// besides: terraind_stage_cpu_seconds{stage,quantile}, terraind_packets_decoded_total,
/// terraind_commands_total, terraind_deadline_miss_longest_run, terraind_stage_present{stage}.
std::string prometheus_text(const PipelineMetrics& m, const std::vector<RingFill>& rings);

/// The same figures as one JSON object; `present` / `absent` name the stages.
std::string metrics_json(const PipelineMetrics& m, const std::vector<RingFill>& rings,
                         const Stages& stages);

}  // namespace terraind::daemon
