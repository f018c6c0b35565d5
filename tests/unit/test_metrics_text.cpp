// Every figure of /metrics and /metrics.json shows its own counter: each counter gets a value
// no other has, and each Prometheus line and JSON key must carry that value. (The renderers
// are written line by line; a line that reads the wrong field would pass every test that sets
// a handful of counters.)
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "terraind/daemon/metrics_text.hpp"
#include "terraind/daemon/stages.hpp"
#include "terraind/pipeline/stage_metrics.hpp"

namespace {

using terraind::Counter;
using terraind::PipelineMetrics;

struct Figure {
  Counter PipelineMetrics::*field;
  const char* prom;  ///< the whole Prometheus series (name and labels), "" where not shown
  const char* json;  ///< the JSON key, "" where not shown
};

// Checked by hand against docs/monitoring.md: the name says what the field counts.
const std::vector<Figure>& figures() {
  using P = PipelineMetrics;
  static const std::vector<Figure> f = {
      {&P::packets_received, "terraind_packets_received_total", "packets_received"},
      {&P::packets_decoded, "terraind_packets_decoded_total", "packets_decoded"},
      {&P::packets_position, "terraind_packets_position_total", "packets_position"},
      {&P::packets_lost, "terraind_packets_lost_total", "packets_lost"},
      {&P::azimuth_resyncs, "terraind_lidar_azimuth_resyncs_total", "azimuth_resyncs"},
      {&P::revolutions_stale, "terraind_lidar_revolutions_stale_total", "revolutions_stale"},
      {&P::blocks_bad_id, "terraind_lidar_blocks_dropped_total{reason=\"bad_block_id\"}", "bad_block_id"},
      {&P::blocks_bad_azimuth, "terraind_lidar_blocks_dropped_total{reason=\"bad_azimuth\"}", "bad_azimuth"},
      {&P::returns_out_of_range, "terraind_lidar_returns_out_of_range_total", "returns_out_of_range"},
      {&P::packets_bad_gps_time, "terraind_lidar_bad_gps_time_total", "packets_bad_gps_time"},
      {&P::kernel_drops, "terraind_socket_kernel_drops_total", "socket_kernel_drops"},
      {&P::socket_errors, "terraind_socket_errors_total", "socket_errors"},
      {&P::scans_total, "terraind_scans_total", "scans_total"},
      {&P::scans_dropped, "terraind_scans_dropped_total", "scans_dropped"},
      {&P::commands_total, "terraind_commands_total", "commands_total"},
      {&P::commands_failed, "terraind_commands_failed_total", "commands_failed"},
      {&P::grids_published, "terraind_grids_published_total", "grids_published"},
      {&P::miss_run_longest, "terraind_deadline_miss_longest_run", "deadline_miss_longest_run"},
      {&P::points_truncated, "terraind_points_truncated_total", "points_truncated"},
      {&P::points_self_filtered, "terraind_points_self_filtered_total", "points_self_filtered"},
      {&P::points_bad_intensity, "terraind_points_bad_intensity_total", "points_bad_intensity"},
      {&P::points_beyond_range, "terraind_points_beyond_range_total", "points_beyond_range"},
      {&P::scans_intensity_mismatch, "terraind_scans_intensity_mismatch_total", "scans_intensity_mismatch"},
      {&P::scans_intensity_rescaled, "terraind_scans_intensity_rescaled_total", "scans_intensity_rescaled"},
      {&P::egomotion_matched, "terraind_egomotion_matched_total", "egomotion_matched"},
      {&P::egomotion_lost, "terraind_egomotion_lost_total", "egomotion_lost"},
      {&P::egomotion_unconstrained, "terraind_egomotion_unconstrained_total", "egomotion_unconstrained"},
      {&P::egomotion_ekf_guesses, "terraind_egomotion_ekf_guesses_total", "egomotion_ekf_guesses"},
      {&P::carried_cells, "terraind_carried_cells", "carried_cells"},
      {&P::disputed_cells, "terraind_mrf_disputed_cells", "mrf_disputed_cells"},
      {&P::sampler_threads, "terraind_mrf_sampler_threads", "mrf_sampler_threads"},
      {&P::detections, "terraind_detections_total", "detections"},
      {&P::tracks_started, "terraind_tracks_total{event=\"started\"}", "started"},
      {&P::tracks_confirmed, "terraind_tracks_total{event=\"confirmed\"}", "confirmed"},
      {&P::tracks_lost, "terraind_tracks_total{event=\"lost\"}", "lost"},
      {&P::tracks_refused, "terraind_tracks_total{event=\"refused\"}", "refused"},
      {&P::tracks_active, "terraind_tracks{state=\"active\"}", "active"},
      {&P::tracks_moving, "terraind_tracks{state=\"moving\"}", "moving"},
      {&P::tracking_resets, "terraind_tracking_resets_total", "resets"},
      {&P::trails_lost, "terraind_trails_lost", "trails_lost"},
      {&P::plan_moving_objects, "terraind_plan_moving_objects", "objects"},
      {&P::plan_moving_ignored, "terraind_plan_moving_ignored_total", "ignored"},
      {&P::plan_moving_refused, "terraind_plan_moving_refused_total", "refused"},
      {&P::plan_moving_stops, "terraind_plan_moving_stops_total", "stops"},
      {&P::plan_unseen_refused, "terraind_plan_unseen_refused_total", "refused"},
      {&P::plan_unseen_stops, "terraind_plan_unseen_stops_total", "stops"},
      {&P::can_error_frames, "terraind_can_error_frames_total{kind=\"all\"}", "error_frames"},
      {&P::can_bus_off, "terraind_can_error_frames_total{kind=\"bus_off\"}", "bus_off"},
      {&P::can_error_passive, "terraind_can_error_frames_total{kind=\"error_passive\"}", "error_passive"},
      {&P::can_tx_timeouts, "terraind_can_error_frames_total{kind=\"tx_timeout\"}", "tx_timeouts"},
      {&P::can_no_ack, "terraind_can_error_frames_total{kind=\"no_ack\"}", "no_ack"},
      {&P::can_rx_dropped, "terraind_can_rx_dropped_total", "rx_dropped"},
      {&P::can_receive_errors, "terraind_can_receive_errors_total", "receive_errors"},
      {&P::status_clients_refused, "terraind_status_clients_refused_total", "status_clients_refused"},
      {&P::status_accept_errors, "terraind_status_accept_errors_total", "status_accept_errors"},
  };
  return f;
}

}  // namespace

TEST(MetricsText, EveryFigureShowsItsOwnCounter) {
  PipelineMetrics m;
  const auto& f = figures();
  for (std::size_t i = 0; i < f.size(); ++i) (m.*(f[i].field)).set(70001 + 13 * i);
  const std::string prom = terraind::daemon::prometheus_text(m, {});
  const std::string json = terraind::daemon::metrics_json(m, {}, terraind::daemon::Stages{});
  for (std::size_t i = 0; i < f.size(); ++i) {
    const std::string v = std::to_string(70001 + 13 * i);
    if (*f[i].prom != '\0') {
      EXPECT_NE(prom.find(std::string("\n") + f[i].prom + " " + v + "\n"), std::string::npos)
          << f[i].prom << " should show " << v;
    }
    if (*f[i].json != '\0') {
      const std::string key = std::string("\"") + f[i].json + "\": " + v;
      const auto at = json.find(key);
      EXPECT_TRUE(at != std::string::npos && (json[at + key.size()] == ',' || json[at + key.size()] == '}' ||
                                              json[at + key.size()] == '\n'))
          << f[i].json << " should show " << v;
    }
  }
}
