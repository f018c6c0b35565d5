// The per-scan pipeline: decode -> scan assembly -> terrain classification -> planner ->
// drive command, on storage allocated at construction. `terraind run` feeds it from the rx
// thread's packet ring, `terraind replay` from a capture or a scan folder: the same object,
// the same code (DESIGN.md "What it does").
//
// Threading: every call below comes from ONE thread (the perception thread in run, the replay
// loop in replay). It never allocates, locks or logs synchronously after construction: log
// lines go through `RtLog`, grids to telemetry through a TripleBuffer (latest wins).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/daemon/nav_readers.hpp"
#include "terraind/daemon/stages.hpp"
#include "terraind/hal/packet_source.hpp"
#include "terraind/pipeline/rt_log.hpp"
#include "terraind/pipeline/stage_metrics.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/triple_buffer.hpp"

namespace terraind::daemon {

/// The latest classified grid, as telemetry receives it (status page, grid publisher).
/// A moving track as the grid's consumers see it (docs/monitoring.md "Track datagrams"), in
/// the scan's levelled grid frame.
struct TrackSummary {
  std::uint32_t id = 0;
  tracking::ObjectClass cls = tracking::ObjectClass::Other;
  float x_m = 0.0F, y_m = 0.0F, yaw_rad = 0.0F, speed_mps = 0.0F, length_m = 0.0F, width_m = 0.0F;
};

struct GridSnapshot {
  bool valid = false;
  std::uint64_t scan_index = 0;
  std::int64_t stamp_ns = 0;
  GridGeometry geometry;
  std::vector<std::uint8_t> cells;  ///< iy * cells + ix, codes of DESIGN.md; sized once
  PlanResult command;
  bool has_tracks = false;            ///< tracking.enabled
  std::vector<TrackSummary> tracks;   ///< the moving tracks; capacity tracking.max_tracks, sized once
  std::size_t track_count = 0;
};

/// Everything one processed scan produced, handed to an observer (replay writes it to files).
struct ScanResult {
  const ScanView* scan = nullptr;
  const LabelGrid* grid = nullptr;              ///< null without a terrain stage
  const std::uint8_t* point_labels = nullptr;   ///< scan->count codes; null without terrain
  const tracking::Tracker* tracker = nullptr;   ///< after this scan (tracking.enabled), else null
  const PlanResult* plan = nullptr;             ///< this scan's plan; null without a planner or a grid
  const std::uint8_t* command_payload = nullptr;
  int command_bytes = 0;                        ///< 0: no command stage; -1: send failed
  std::int64_t command_stamp_ns = 0;
};

class ScanObserver {
 public:
  virtual ~ScanObserver() = default;
  virtual void on_scan_done(const ScanResult& r) = 0;
};

class Perception {
 public:
  /// Largest scan the per-point buffers hold (an HDL-64E S3 revolution at 5 Hz is about
  /// 444,000 returns in dual-return mode; larger scans are cut there and counted).
  static constexpr std::size_t kMaxScanPoints = 1u << 19;

  /// `capture_clock` (replay): the safety monitor and the command frames run on the capture's
  /// clock (the scan stamps), and deadline misses, though measured and counted, are not fed to
  /// the safety monitor, so that the outputs depend on the input alone. Live (false): the
  /// safety clock is CLOCK_MONOTONIC and frames carry the bus's wall clock.
  Perception(const config::Config& cfg, Stages stages, PipelineMetrics& metrics, RtLog& log,
             TripleBuffer<GridSnapshot>* grids = nullptr, ScanObserver* observer = nullptr,
             bool capture_clock = false);

  /// One datagram. `arrival_mono_ns`: CLOCK_MONOTONIC when it arrived (run) or was handed over
  /// (replay); the end-to-end deadline runs from it. `backlog_packets`: datagrams still waiting
  /// behind this one; a completed scan is dropped whole when they exceed the configured
  /// backlog, so the pipeline catches up instead of falling further behind.
  void on_packet(const hal::Datagram& d, std::int64_t arrival_mono_ns, std::size_t backlog_packets);
  /// A whole scan given as points (replay of a scan folder): skips decoding and assembly.
  void on_scan(const ScanView& scan, std::int64_t arrival_mono_ns);
  /// The perception thread's own navigation inputs, into `ring` (drained by the egomotion
  /// thread, StageOptions::nav_rings). egomotion.lidar_gps: position packets (to
  /// lidar.position_port) become GPS measurements instead of being dropped as not lidar data,
  /// counted in packets_position. egomotion.radar_pulses_per_m: after each command tick the
  /// ground-speed pulses become speed measurements. Call before the first packet.
  void set_nav_ring(NavRing& ring, const config::Config& cfg);
  /// End of input: processes the final partial revolution, if the front end holds one.
  void finish(std::int64_t now_mono_ns);
  /// Live only: call when no datagram came for a while; sends a command period's stop /
  /// hold frames when the last command is older than the command period. Returns the time
  /// (CLOCK_MONOTONIC) by which it wants to be called again.
  std::int64_t idle(std::int64_t now_mono_ns);
  /// Last words on the bus (a stop frame), system-OK low. Call once, from the same thread.
  void shutdown(std::int64_t now_mono_ns);

  [[nodiscard]] const Stages& stages() const { return stages_; }
  /// fn(index) once on each helper thread of the stages (TerrainStage::on_worker_threads).
  /// Call from the perception thread before the first scan.
  void on_worker_threads(const std::function<void(int)>& fn) {
    if (stages_.terrain) stages_.terrain->on_worker_threads(fn);
  }
  /// A snapshot prototype sized for this pipeline's grid (for the TripleBuffer).
  [[nodiscard]] static GridSnapshot snapshot_prototype(const config::Config& cfg,
                                                       const Stages& stages);

 private:
  void scan_complete(std::int64_t arrival_mono_ns, std::size_t backlog_packets);
  /// The front end's totals (FrontEndCounts) into the metrics (once per revolution).
  void note_front_end();
  void run_scan(const ScanView& scan, std::int64_t arrival_mono_ns, std::int64_t front_cpu_ns);
  void poll_radar();
  /// Counts a command stage's result (>= 0 sent, < 0 refused by the bus); a refusal is logged
  /// the first time and every 100th after, without allocating.
  void count_command(int result);
  /// The vehicle bus's reports as of that command (CommandStage::bus_stats) into the metrics;
  /// a new bus-off or error-passive report is logged.
  void note_bus();

  Stages stages_;
  PipelineMetrics& m_;
  RtLog& log_;
  TripleBuffer<GridSnapshot>* grids_;
  ScanObserver* observer_;
  int max_backlog_scans_;
  bool capture_clock_;
  std::int64_t deadline_ns_;
  std::int64_t last_command_mono_ns_ = 0;
  std::int64_t last_stamp_ns_ = 0;
  LabelGrid grid_;
  std::vector<std::uint8_t> point_labels_;
  std::uint8_t payload_[8] = {};
  StageAccumulator decode_acc_;
  StageAccumulator assemble_acc_;
  std::uint64_t packets_in_scan_ = 0;
  std::uint64_t last_scan_packets_ = 0;
  std::uint64_t scan_drops_logged_ = 0;
  std::unique_ptr<LidarGpsDecoder> lidar_gps_;
  std::unique_ptr<RingSink> lidar_gps_sink_;
  std::uint16_t position_port_ = 0;
  std::unique_ptr<egomotion::PulseSpeed> radar_;
  std::unique_ptr<RingSink> radar_sink_;
  double radar_sigma_mps_ = 0.1;
};

}  // namespace terraind::daemon
