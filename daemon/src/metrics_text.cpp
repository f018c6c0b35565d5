#include "terraind/daemon/metrics_text.hpp"

#include <cstdio>
#include <initializer_list>
#include <sstream>

#include "terraind/pipeline/egomotion/ekf.hpp"

namespace terraind::daemon {

namespace {

constexpr double kQuantiles[] = {0.5, 0.9, 0.99, 1.0};

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
std::string sec(std::int64_t ns) { return num(static_cast<double>(ns) * 1e-9); }

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o;
}

void summary(std::ostringstream& o, const char* name, const char* help, const PipelineMetrics& m,
             bool cpu) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " summary\n";
  for (int i = 0; i < kNumStages; ++i) {
    const auto st = static_cast<Stage>(i);
    const StageStats& s = m.stage(st);
    if (!s.present) continue;
    const DurationHistogram& h = cpu ? s.cpu : s.wall;
    for (double q : kQuantiles) {
      o << name << "{stage=\"" << stage_name(st) << "\",quantile=\"" << num(q) << "\"} "
        << sec(h.quantile_ns(q)) << '\n';
    }
    o << name << "_sum{stage=\"" << stage_name(st) << "\"} "
      << sec(static_cast<std::int64_t>(h.sum_ns())) << '\n';
    o << name << "_count{stage=\"" << stage_name(st) << "\"} " << h.count() << '\n';
  }
}

// One metric family of a single sample; v an integer or num()'s text of a real value.
template <typename V>
void family(std::ostringstream& o, const char* name, const char* help, const char* type, const V& v) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n'
    << name << ' ' << v << '\n';
}
void counter(std::ostringstream& o, const char* name, const char* help, std::uint64_t v) {
  family(o, name, help, "counter", v);
}
void gauge(std::ostringstream& o, const char* name, const char* help, std::uint64_t v) {
  family(o, name, help, "gauge", v);
}
void real_gauge(std::ostringstream& o, const char* name, const char* help, double v) {
  family(o, name, help, "gauge", num(v));
}

// One metric family with one sample per value of `label` (name{label="value"} count).
struct Sample {
  const char* value;
  std::uint64_t count;
};
void labelled(std::ostringstream& o, const char* name, const char* help, const char* type, const char* label,
              std::initializer_list<Sample> samples) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
  for (const Sample& s : samples) o << name << '{' << label << "=\"" << s.value << "\"} " << s.count << '\n';
}

/// The serial readers' counts, one family per quantity, labelled by sensor.
void nav_counters(std::ostringstream& o, const PipelineMetrics& m) {
  struct Family {
    const char* name;
    const char* help;
    const Counter NavSensorMetrics::*field;
    const char* type = "counter";
  };
  static constexpr Family kFamilies[] = {
      {"terraind_nav_bytes_total", "Bytes read from the IMU / GPS serial port.", &NavSensorMetrics::bytes},
      {"terraind_nav_messages_total", "Xbus messages / NMEA sentences parsed.", &NavSensorMetrics::messages},
      {"terraind_nav_measurements_total", "Measurements handed to the EKF's ring.", &NavSensorMetrics::measurements},
      {"terraind_nav_dropped_total", "Measurements dropped: the ring to the egomotion thread was full.",
       &NavSensorMetrics::ring_full},
      {"terraind_nav_bad_total", "Messages refused: checksum, malformed, oversize or cut short.", &NavSensorMetrics::bad},
      {"terraind_nav_unused_total", "Good messages without anything the EKF uses (other kinds, no fix).",
       &NavSensorMetrics::unused},
      {"terraind_nav_read_errors_total", "Failed reads of the serial port.", &NavSensorMetrics::read_errors},
      {"terraind_nav_reconnects_total", "Times the lost serial port was opened again.", &NavSensorMetrics::reconnects},
      {"terraind_nav_clock_restarts_total", "Times the device's clock went back (the anchor started again).",
       &NavSensorMetrics::clock_restarts},
      {"terraind_nav_port_lost", "1 while the serial port is lost and not open again.", &NavSensorMetrics::port_lost,
       "gauge"},
  };
  for (const Family& f : kFamilies) {
    o << "# HELP " << f.name << ' ' << f.help << "\n# TYPE " << f.name << ' ' << f.type << '\n';
    for (int i = 0; i < kNumNavSensors; ++i) {
      o << f.name << "{sensor=\"" << nav_sensor_name(static_cast<NavSensor>(i)) << "\"} "
        << (m.nav[static_cast<std::size_t>(i)].*f.field).get() << '\n';
    }
  }
}

}  // namespace

std::string prometheus_text(const PipelineMetrics& m, const std::vector<RingFill>& rings) {
  std::ostringstream o;
  counter(o, "terraind_packets_received_total", "Lidar datagrams received.",
          m.packets_received.get());
  counter(o, "terraind_packets_decoded_total", "Lidar datagrams decoded into points.",
          m.packets_decoded.get());
  counter(o, "terraind_packets_position_total",
          "Position packets taken as GPS input (egomotion.lidar_gps); received = decoded + position + dropped.",
          m.packets_position.get());
  o << "# HELP terraind_packets_dropped_total Lidar datagrams dropped, by reason.\n"
       "# TYPE terraind_packets_dropped_total counter\n";
  for (int i = 0; i < kNumDropReasons; ++i) {
    const auto r = static_cast<DropReason>(i);
    o << "terraind_packets_dropped_total{reason=\"" << drop_reason_name(r) << "\"} "
      << m.packets_dropped[static_cast<std::size_t>(i)].get() << '\n';
  }
  counter(o, "terraind_packets_lost_total",
          "Lidar data packets never received, estimated from the gaps in their azimuths.",
          m.packets_lost.get());
  counter(o, "terraind_lidar_revolutions_stale_total",
          "Revolutions dropped unfinished: the lidar packets stopped for more than lidar.max_packet_gap_ms.",
          m.revolutions_stale.get());
  counter(o, "terraind_lidar_azimuth_resyncs_total",
          "Times the lidar's azimuth went back and the scan assembly followed it (a sensor restart).",
          m.azimuth_resyncs.get());
  labelled(o, "terraind_lidar_blocks_dropped_total", "Firing blocks of decoded packets dropped, by reason.",
           "counter", "reason", {{"bad_block_id", m.blocks_bad_id.get()}, {"bad_azimuth", m.blocks_bad_azimuth.get()}});
  counter(o, "terraind_lidar_returns_out_of_range_total",
          "Returns outside lidar.min_range_m and lidar.max_range_m, dropped by the decoder.",
          m.returns_out_of_range.get());
  counter(o, "terraind_lidar_bad_gps_time_total",
          "Lidar packets whose GPS time lay beyond an hour: stamped with their arrival instead.",
          m.packets_bad_gps_time.get());
  counter(o, "terraind_socket_errors_total",
          "Failed reads of the lidar sockets (the rx thread pauses 10 ms after each).",
          m.socket_errors.get());
  counter(o, "terraind_socket_kernel_drops_total",
          "Lidar datagrams the kernel dropped (socket buffer full) before the daemon saw them.",
          m.kernel_drops.get());
  counter(o, "terraind_scans_total", "Scans that went through the whole pipeline.",
          m.scans_total.get());
  counter(o, "terraind_scans_dropped_total", "Whole scans skipped because work piled up.",
          m.scans_dropped.get());
  counter(o, "terraind_commands_total", "Drive commands sent.", m.commands_total.get());
  counter(o, "terraind_commands_failed_total",
          "Drive commands the vehicle bus refused (write error, no receiver, queue full).",
          m.commands_failed.get());
  counter(o, "terraind_grids_published_total",
          "Classified grids handed to the status endpoint and the grid datagram socket.",
          m.grids_published.get());
  counter(o, "terraind_status_clients_refused_total",
          "Status connections closed at once because status.max_clients were open.",
          m.status_clients_refused.get());
  counter(o, "terraind_status_accept_errors_total",
          "Connections the status endpoint failed to accept (descriptors exhausted, ...); it tries again.",
          m.status_accept_errors.get());
  counter(o, "terraind_points_truncated_total", "Points beyond the per-scan buffers.",
          m.points_truncated.get());
  counter(o, "terraind_scans_intensity_mismatch_total",
          "Scans whose mean intensity lies outside the feature model's intensity range "
          "(features.intensity_scale or the model does not fit the sensor).",
          m.scans_intensity_mismatch.get());
  counter(o, "terraind_scans_intensity_rescaled_total",
          "Of those, scans classified with their intensities rescaled to the model's training mean "
          "(features.intensity_mismatch: rescale).",
          m.scans_intensity_rescaled.get());
  real_gauge(o, "terraind_intensity_rescale_factor",
             "The last scan's intensity rescale factor: the model's training mean over the mean of the last "
             "features.intensity_rescale_scans rescaled scans (1: not rescaled).",
             m.intensity_rescale.get());
  counter(o, "terraind_egomotion_matched_total",
          "Scans registered to the previous one by ICP (egomotion.source icp).",
          m.egomotion_matched.get());
  counter(o, "terraind_egomotion_lost_total",
          "Scans whose motion was not found or not believed; the carried-over grid was forgotten.",
          m.egomotion_lost.get());
  gauge(o, "terraind_carried_cells", "Cells of the last grid holding a label carried over from earlier scans.",
        m.carried_cells.get());
  gauge(o, "terraind_mrf_disputed_cells",
        "Cells of the last grid the annealing runs did not agree on (mrf.runs > 1; 0 with one run).",
        m.disputed_cells.get());
  gauge(o, "terraind_mrf_sampler_threads",
        "Threads the last scan's sampler ran on (mrf.pool_min_cells, mrf.pool_choose_scans).",
        m.sampler_threads.get());
  counter(o, "terraind_egomotion_unconstrained_total",
          "Registered scans whose scene did not fix the motion along one direction (a corridor): "
          "along it the motion is the guess's.",
          m.egomotion_unconstrained.get());
  counter(o, "terraind_egomotion_ekf_guesses_total",
          "Scans whose ICP started from the EKF's motion (egomotion.guess ekf).",
          m.egomotion_ekf_guesses.get());
  counter(o, "terraind_detections_total", "Object candidates shaped like a vehicle or a pedestrian (tracking.enabled).",
          m.detections.get());
  labelled(o, "terraind_tracks_total", "Moving-object tracks by event (docs/tracking.md).", "counter", "event",
           {{"started", m.tracks_started.get()},
            {"confirmed", m.tracks_confirmed.get()},
            {"lost", m.tracks_lost.get()},
            {"refused", m.tracks_refused.get()}});
  counter(o, "terraind_tracking_resets_total",
          "Times the tracker forgot every track and trail (egomotion lost, a gap in the scans).",
          m.tracking_resets.get());
  labelled(o, "terraind_tracks", "Tracks after the last scan: all, and those shown to move.", "gauge", "state",
           {{"active", m.tracks_active.get()}, {"moving", m.tracks_moving.get()}});
  gauge(o, "terraind_trails_lost", "Trails of lost moving tracks kept for the trail prior.", m.trails_lost.get());
  gauge(o, "terraind_plan_moving_objects", "Moving tracks the last plan kept clear of (planner.avoid_moving).",
        m.plan_moving_objects.get());
  counter(o, "terraind_plan_moving_ignored_total",
          "Moving tracks beyond the planner's table of moving objects, left out of a plan.",
          m.plan_moving_ignored.get());
  counter(o, "terraind_plan_moving_refused_total",
          "Templates free of Obstacle cells that a moving object's predicted path refused.",
          m.plan_moving_refused.get());
  labelled(o, "terraind_can_error_frames_total", "Error frames the vehicle bus reported, by kind (all: every one).",
           "counter", "kind",
           {{"all", m.can_error_frames.get()},
            {"bus_off", m.can_bus_off.get()},
            {"error_passive", m.can_error_passive.get()},
            {"tx_timeout", m.can_tx_timeouts.get()},
            {"no_ack", m.can_no_ack.get()}});
  counter(o, "terraind_can_rx_dropped_total", "Frames for terraind the kernel dropped (SO_RXQ_OVFL).",
          m.can_rx_dropped.get());
  counter(o, "terraind_can_receive_errors_total", "Failed or malformed reads on the vehicle bus.",
          m.can_receive_errors.get());
  counter(o, "terraind_plan_unseen_refused_total",
          "Templates free of Obstacle cells refused because more than planner.max_unknown_share of "
          "their corridor is Unknown.",
          m.plan_unseen_refused.get());
  counter(o, "terraind_plan_unseen_stops_total",
          "Plans that found no template, some of them refused as unseen: the vehicle stopped (a blind "
          "or covered lidar shows here).",
          m.plan_unseen_stops.get());
  counter(o, "terraind_plan_moving_stops_total",
          "Plans that found no template, some of them refused for a moving object: the vehicle stopped.",
          m.plan_moving_stops.get());
  o << "# HELP terraind_ekf_inputs_total EKF inputs by kind and outcome (docs/egomotion.md).\n"
       "# TYPE terraind_ekf_inputs_total counter\n";
  for (int k = 0; k < kNumEkfInputs; ++k) {
    for (int r = 0; r < kNumEkfOutcomes; ++r) {
      o << "terraind_ekf_inputs_total{input=\"" << egomotion::to_string(static_cast<egomotion::EkfInput>(k))
        << "\",outcome=\"" << egomotion::to_string(static_cast<egomotion::EkfStatus>(r)) << "\"} "
        << m.ekf_inputs[static_cast<std::size_t>(k)][static_cast<std::size_t>(r)].get() << '\n';
    }
  }
  nav_counters(o, m);
  counter(o, "terraind_points_self_filtered_total",
          "Points left out as the vehicle's own returns (lidar.self_filter).",
          m.points_self_filtered.get());
  counter(o, "terraind_points_bad_intensity_total",
          "Returns left out of the grid because their intensity is not a number in 0-1e6.",
          m.points_bad_intensity.get());
  counter(o, "terraind_points_beyond_range_total",
          "Returns left out of the grid because they lie more than 1 km from the sensor along an axis.",
          m.points_beyond_range.get());
  o << "# HELP terraind_deadline_misses_total Samples over their budget, by stage "
       "(end_to_end: last packet to command over the deadline).\n"
       "# TYPE terraind_deadline_misses_total counter\n";
  for (int i = 0; i < kNumStages; ++i) {
    const auto st = static_cast<Stage>(i);
    o << "terraind_deadline_misses_total{stage=\"" << stage_name(st) << "\"} "
      << m.stage(st).misses.get() << '\n';
  }
  gauge(o, "terraind_deadline_miss_longest_run", "Longest run of consecutive end-to-end misses.",
        m.miss_run_longest.get());
  summary(o, "terraind_stage_seconds", "Wall time per scan and stage.", m, false);
  summary(o, "terraind_stage_cpu_seconds", "CPU time (thread) per scan and stage.", m, true);
  o << "# HELP terraind_ring_fill_ratio Fill of each ring, 0..1.\n"
       "# TYPE terraind_ring_fill_ratio gauge\n";
  for (const auto& r : rings) {
    o << "terraind_ring_fill_ratio{ring=\"" << r.name << "\"} " << num(r.ratio) << '\n';
  }
  o << "# HELP terraind_stage_present Whether the stage exists in this build (1) or not (0).\n"
       "# TYPE terraind_stage_present gauge\n";
  for (int i = 0; i < kNumStages; ++i) {
    const auto st = static_cast<Stage>(i);
    o << "terraind_stage_present{stage=\"" << stage_name(st) << "\"} "
      << (m.stage(st).present ? 1 : 0) << '\n';
  }
  return o.str();
}

std::string metrics_json(const PipelineMetrics& m, const std::vector<RingFill>& rings,
                         const Stages& stages) {
  std::ostringstream o;
  o << "{\n  \"packets_received\": " << m.packets_received.get()
    << ",\n  \"packets_decoded\": " << m.packets_decoded.get()
    << ",\n  \"packets_position\": " << m.packets_position.get()
    << ",\n  \"packets_lost\": " << m.packets_lost.get()
    << ",\n  \"azimuth_resyncs\": " << m.azimuth_resyncs.get()
    << ",\n  \"revolutions_stale\": " << m.revolutions_stale.get()
    << ",\n  \"blocks_dropped\": {\"bad_block_id\": " << m.blocks_bad_id.get()
    << ", \"bad_azimuth\": " << m.blocks_bad_azimuth.get() << '}'
    << ",\n  \"returns_out_of_range\": " << m.returns_out_of_range.get()
    << ",\n  \"packets_bad_gps_time\": " << m.packets_bad_gps_time.get() << ",\n  \"packets_dropped\": {";
  for (int i = 0; i < kNumDropReasons; ++i) {
    o << (i ? ", " : "") << '"' << drop_reason_name(static_cast<DropReason>(i))
      << "\": " << m.packets_dropped[static_cast<std::size_t>(i)].get();
  }
  o << "},\n  \"scans_total\": " << m.scans_total.get()
    << ",\n  \"scans_dropped\": " << m.scans_dropped.get()
    << ",\n  \"commands_total\": " << m.commands_total.get()
    << ",\n  \"commands_failed\": " << m.commands_failed.get()
    << ",\n  \"socket_kernel_drops\": " << m.kernel_drops.get()
    << ",\n  \"points_truncated\": " << m.points_truncated.get()
    << ",\n  \"points_self_filtered\": " << m.points_self_filtered.get()
    << ",\n  \"points_bad_intensity\": " << m.points_bad_intensity.get()
    << ",\n  \"points_beyond_range\": " << m.points_beyond_range.get()
    << ",\n  \"scans_intensity_mismatch\": " << m.scans_intensity_mismatch.get()
    << ",\n  \"scans_intensity_rescaled\": " << m.scans_intensity_rescaled.get()
    << ",\n  \"intensity_rescale_factor\": " << num(m.intensity_rescale.get())
    << ",\n  \"egomotion_matched\": " << m.egomotion_matched.get()
    << ",\n  \"egomotion_lost\": " << m.egomotion_lost.get()
    << ",\n  \"carried_cells\": " << m.carried_cells.get()
    << ",\n  \"mrf_disputed_cells\": " << m.disputed_cells.get()
    << ",\n  \"mrf_sampler_threads\": " << m.sampler_threads.get()
    << ",\n  \"egomotion_ekf_guesses\": " << m.egomotion_ekf_guesses.get()
    << ",\n  \"egomotion_unconstrained\": " << m.egomotion_unconstrained.get()
    << ",\n  \"detections\": " << m.detections.get()
    << ",\n  \"tracks\": {\"started\": " << m.tracks_started.get() << ", \"confirmed\": " << m.tracks_confirmed.get()
    << ", \"lost\": " << m.tracks_lost.get() << ", \"refused\": " << m.tracks_refused.get()
    << ", \"active\": " << m.tracks_active.get() << ", \"moving\": " << m.tracks_moving.get()
    << ", \"trails_lost\": " << m.trails_lost.get() << ", \"resets\": " << m.tracking_resets.get() << "}"
    << ",\n  \"plan_moving\": {\"objects\": " << m.plan_moving_objects.get()
    << ", \"ignored\": " << m.plan_moving_ignored.get() << ", \"refused\": " << m.plan_moving_refused.get()
    << ", \"stops\": " << m.plan_moving_stops.get() << "}"
    << ",\n  \"can\": {\"error_frames\": " << m.can_error_frames.get() << ", \"bus_off\": " << m.can_bus_off.get()
    << ", \"error_passive\": " << m.can_error_passive.get() << ", \"tx_timeouts\": " << m.can_tx_timeouts.get()
    << ", \"no_ack\": " << m.can_no_ack.get() << ", \"rx_dropped\": " << m.can_rx_dropped.get()
    << ", \"receive_errors\": " << m.can_receive_errors.get() << "}"
    << ",\n  \"plan_unseen\": {\"refused\": " << m.plan_unseen_refused.get()
    << ", \"stops\": " << m.plan_unseen_stops.get() << "}";
  o << ",\n  \"ekf_inputs\": {";
  for (int k = 0; k < kNumEkfInputs; ++k) {
    o << (k ? ", " : "") << '"' << egomotion::to_string(static_cast<egomotion::EkfInput>(k)) << "\": {";
    for (int r = 0; r < kNumEkfOutcomes; ++r) {
      o << (r ? ", " : "") << '"' << egomotion::to_string(static_cast<egomotion::EkfStatus>(r)) << "\": "
        << m.ekf_inputs[static_cast<std::size_t>(k)][static_cast<std::size_t>(r)].get();
    }
    o << '}';
  }
  o << "},\n  \"nav\": {";
  for (int i = 0; i < kNumNavSensors; ++i) {
    const NavSensorMetrics& n = m.nav[static_cast<std::size_t>(i)];
    o << (i ? ", " : "") << '"' << nav_sensor_name(static_cast<NavSensor>(i)) << "\": {\"bytes\": " << n.bytes.get()
      << ", \"messages\": " << n.messages.get() << ", \"measurements\": " << n.measurements.get()
      << ", \"dropped\": " << n.ring_full.get() << ", \"bad\": " << n.bad.get() << ", \"unused\": " << n.unused.get()
      << ", \"read_errors\": " << n.read_errors.get() << ", \"reconnects\": " << n.reconnects.get()
      << ", \"port_lost\": " << n.port_lost.get() << ", \"clock_restarts\": " << n.clock_restarts.get() << '}';
  }
  o << '}'

    << ",\n  \"grids_published\": " << m.grids_published.get()
    << ",\n  \"status_accept_errors\": " << m.status_accept_errors.get()
    << ",\n  \"status_clients_refused\": " << m.status_clients_refused.get()
    << ",\n  \"socket_errors\": " << m.socket_errors.get()
    << ",\n  \"deadline_miss_longest_run\": " << m.miss_run_longest.get()
    << ",\n  \"stages\": {\"present\": [";
  for (std::size_t i = 0; i < stages.present.size(); ++i) {
    o << (i ? ", " : "") << '"' << json_escape(stages.present[i]) << '"';
  }
  o << "], \"absent\": [";
  for (std::size_t i = 0; i < stages.absent.size(); ++i) {
    o << (i ? ", " : "") << '"' << json_escape(stages.absent[i]) << '"';
  }
  o << "]},\n  \"stage_seconds\": {";
  bool first = true;
  for (int i = 0; i < kNumStages; ++i) {
    const auto st = static_cast<Stage>(i);
    const StageStats& s = m.stage(st);
    if (!s.present) continue;
    o << (first ? "" : ",") << "\n    \"" << stage_name(st) << "\": {\"count\": " << s.wall.count()
      << ", \"misses\": " << s.misses.get() << ", \"budget\": " << sec(s.budget_ns)
      << ", \"wall\": {";
    for (int k = 0; k < 4; ++k) {
      o << (k ? ", " : "") << "\"p" << num(kQuantiles[k] * 100) << "\": "
        << sec(s.wall.quantile_ns(kQuantiles[k]));
    }
    o << "}, \"cpu\": {";
    for (int k = 0; k < 4; ++k) {
      o << (k ? ", " : "") << "\"p" << num(kQuantiles[k] * 100) << "\": "
        << sec(s.cpu.quantile_ns(kQuantiles[k]));
    }
    o << "}}";
    first = false;
  }
  o << "\n  },\n  \"rings\": {";
  for (std::size_t i = 0; i < rings.size(); ++i) {
    o << (i ? ", " : "") << '"' << rings[i].name << "\": " << num(rings[i].ratio);
  }
  o << "}\n}\n";
  return o.str();
}

}  // namespace terraind::daemon
