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

struct PipelineConfig {
  double deadline_ms = 67.0;      ///< last packet -> drive command; <= the sensor's scan period
  int packet_ring_slots = 4096;
  int scan_ring_slots = 2;
};

struct StatusConfig {
  std::string address = "127.0.0.1:8080";  ///< host:port of /metrics and /, empty = off
  std::string grid_publish_address;        ///< host:port of the grid datagram socket, empty = off
};

struct LogConfig {
  std::string level = "info";     ///< trace | debug | info | warn | error | off
};

}  // namespace terraind::config
