// lidar: section (owned by the ingestion area).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace terraind::config {

/// Sensor mounting pose on the vehicle (vehicle frame, REP-103), metres and degrees.
struct MountPose {
  double x_m = 0.0, y_m = 0.0, z_m = 1.73;
  double roll_deg = 0.0, pitch_deg = 0.0, yaw_deg = 0.0;
};

/// lidar.self_filter: box in the sensor frame (m) holding the vehicle's own returns; points
/// inside are left out of the terrain grid, counted, and labelled Unknown (docs/terrain.md).
/// Off when the key is absent.
struct SelfFilterConfig {
  bool enabled = false;
  double x_min_m = 0.0, x_max_m = 0.0;
  double y_min_m = 0.0, y_max_m = 0.0;
  double z_min_m = 0.0, z_max_m = 0.0;
};

struct LidarConfig {
  std::string sensor = "auto";            ///< hdl64e | hdl32e | vlp16 | auto
  std::filesystem::path calibration;      ///< db.xml or ROS yaml; empty = sensor defaults
  std::string address = "0.0.0.0";        ///< bind address for the data port
  std::uint16_t port = 2368;              ///< data packets
  std::uint16_t position_port = 8308;     ///< position packets (0 = off)
  std::string source_address;             ///< accept datagrams only from here (empty = any)
  int rcvbuf_bytes = 8 * 1024 * 1024;     ///< SO_RCVBUF request
  /// With both ports received (terraind record): how long a datagram arriving alone waits
  /// for an earlier one still on its way to the other socket (hal/udp_source.hpp).
  std::uint32_t reorder_hold_us = 200;
  double cut_angle_deg = 0.0;             ///< a revolution ends where azimuth wraps past this
  /// Packets that stop for longer than this leave the revolution in progress stale: it is
  /// dropped (counted), not completed seconds later by the packets that come back.
  double max_packet_gap_ms = 100.0;
  double rpm = 600.0;                     ///< nominal rotation rate (scan period = 60/rpm s)
  double min_range_m = 0.9;               ///< returns closer than this are dropped
  double max_range_m = 120.0;
  /// HDL-64E S2/S3 return mode: auto (the unit's status cycle) | strongest | last | dual
  std::string hdl64_return_mode = "auto";
  /// Points a revolution holds (more are dropped and counted); 0: the sensor's most at its
  /// slowest rotation in dual-return mode, + 10 % (hal/velodyne/sensor.hpp).
  std::uint32_t max_scan_points = 0;
  MountPose mount;
  SelfFilterConfig self_filter;
};

}  // namespace terraind::config
