// threads:, pipeline:, status:, log: sections (owned by the daemon area).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace terraind::config {

struct ThreadsConfig {
  bool mlockall = false;
  int rx_priority = 0;            ///< SCHED_FIFO priority, 0 = SCHED_OTHER
  int perception_priority = 0;
  std::vector<int> rx_cpus;       ///< CPU affinity (empty = any)
  std::vector<int> perception_cpus;
};

/// Per-stage wall-time budgets; a stage over its budget counts a deadline miss for that stage
/// (terraind_deadline_misses_total{stage=...}). 0 = no budget of its own (the end-to-end
/// deadline still applies to the whole scan).
struct StageBudgetsConfig {
  double decode_ms = 0.0;         ///< all packets of one scan together
  double assemble_ms = 0.0;
  double classify_ms = 0.0;
  double plan_ms = 0.0;
  double command_ms = 0.0;
};

struct PipelineConfig {
  double deadline_ms = 67.0;      ///< last packet -> drive command; <= the sensor's scan period
  int packet_ring_slots = 4096;   ///< rx -> perception ring; full => newest datagram dropped
  /// When a scan completes while more than this many scans' worth of packets wait in the packet
  /// ring, the scan is dropped whole (counted) so the pipeline catches up with the sensor.
  int max_backlog_scans = 1;
  StageBudgetsConfig stage_budget;
};

struct StatusConfig {
  std::string address = "127.0.0.1:8080";  ///< host:port of /metrics and /, empty = off
  std::string grid_publish_address;        ///< host:port of the grid datagram socket, empty = off
  double period_s = 0.5;                   ///< telemetry tick: metrics snapshot, grid publish
  double client_timeout_s = 5.0;           ///< a client's request, and its reply, within this
  int max_clients = 16;                    ///< connections open at once; more are refused
};

struct LogConfig {
  std::string level = "info";     ///< trace | debug | info | warn | error | off
  int ring_slots = 1024;          ///< records queued for the asynchronous logger; full => dropped
};

}  // namespace terraind::config
