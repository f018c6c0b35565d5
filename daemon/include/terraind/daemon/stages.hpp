// The per-scan pipeline's stages as the perception thread sees them. Each capability area's
// code (Velodyne decoder + scan assembler, terrain classifier, planner, vehicle bus) is wrapped
// in one of these by daemon/src/stage_factory.cpp; a stage missing from this build stays null,
// the pipeline runs the stages that exist and reports the others as absent (log line at
// start-up, `stages` in metrics.json, terraind_stage_present in /metrics). No stage is faked.
//
// Contract for every stage: storage allocated in the constructor; the per-packet / per-scan
// calls neither allocate, lock nor log; failures are status codes and counters.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include "terraind/pipeline/tracking/tracker.hpp"
#include <string>
#include <vector>

#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/packet_source.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/stage_metrics.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"

namespace terraind::daemon {

/// A complete scan (one revolution) in storage the front end owns, valid until its next call.
struct ScanView {
  const Point* points = nullptr;
  std::size_t count = 0;
  std::uint64_t index = 0;       ///< scans numbered from 0 in arrival order
  std::int64_t stamp_ns = 0;     ///< capture / sensor clock of the scan's last packet
  bool partial = false;          ///< first or last revolution of a recording
  std::size_t overflow = 0;      ///< returns dropped before this view: the scan was full
};

/// Per-scan counts of the terrain stage.
struct TerrainScanCounts {
  std::size_t self_filtered = 0;    ///< points left out as the vehicle's own (lidar.self_filter)
  std::size_t dropped = 0;          ///< points beyond the classifier's buffers (Unknown)
  bool intensity_mismatch = false;  ///< mean intensity outside the model's intensity range
  float mean_intensity = 0.0F;      ///< after features.intensity_scale
  bool intensity_dropped = false;   ///< ... and classified without the intensity features
  float intensity_rescale = 1.0F;   ///< ... or with its intensities times this (features.intensity_mismatch: rescale)
  int intensity_rescale_scans = 0;  ///< ... the training mean over the mean of this many scans
  std::size_t bad_intensity = 0;    ///< returns with an intensity outside 0-1e6 or NaN (left out, Unknown)
  std::size_t beyond_range = 0;     ///< returns over 1 km out along an axis (left out, Unknown)
  /// The scan's registration (egomotion.source icp); none when egomotion is off.
  std::optional<egomotion::MotionStatus> egomotion;
  int carried_cells = 0;            ///< cells carrying a label from earlier scans
  int disputed_cells = 0;           ///< cells the annealing runs disagreed on (mrf.runs > 1)
  int sampler_threads = 0;          ///< threads the sampler ran on
  /// mrf.pool_choose_scans: set on the scan that ended the trial of the sampler's two paths.
  std::optional<terrain::PoolChoice> pool_choice;
  bool ekf_guess = false;           ///< the registration started from the EKF's motion
  bool egomotion_unconstrained = false;  ///< Ok, but along a corridor the guess's motion
  bool has_ekf = false;             ///< the EKF runs (navigation inputs configured)
  /// The EKF's input outcomes so far, by egomotion::EkfInput and EkfStatus (as counted by it).
  std::array<std::array<std::uint64_t, kNumEkfOutcomes>, kNumEkfInputs> ekf_inputs{};
  /// The moving-object tracker (tracking.enabled): its counts so far; none when off.
  std::optional<tracking::TrackerStats> tracking;
};

/// Decoding and scan assembly: datagrams in, revolutions out (Velodyne area).
class LidarFrontEnd {
 public:
  enum class PacketResult : std::uint8_t {
    Decoded,    ///< points taken; call assemble()
    NotLidar,   ///< not a data packet of the configured sensor (dropped, counted)
    Malformed,  ///< the decoder rejected it (dropped, counted)
  };
  virtual ~LidarFrontEnd() = default;
  /// Decode stage: one datagram into the front end's packet buffer.
  [[nodiscard]] virtual PacketResult decode(const hal::Datagram& d) = 0;
  enum class AssembleResult : std::uint8_t {
    Taken,       ///< added to the revolution in progress
    Revolution,  ///< ... and a revolution is complete: scan()
    Late,        ///< at or behind the last packet assembled: a duplicate or overtaken (dropped, counted)
  };
  /// Assemble stage: adds the packet decoded last.
  [[nodiscard]] virtual AssembleResult assemble() = 0;
  /// Totals since the start of what the decoder and the assembler left out inside packets
  /// they took, or never saw: for the metrics, read once per revolution.
  struct FrontEndCounts {
    std::uint64_t lost_packets = 0;     ///< never received, estimated from the azimuth gaps
    std::uint64_t azimuth_resyncs = 0;  ///< the azimuth went back and the assembler followed it
    std::uint64_t bad_block_id = 0;     ///< blocks dropped: an id the sensor does not send
    std::uint64_t bad_azimuth = 0;      ///< blocks dropped: an azimuth above 36000
    std::uint64_t out_of_range = 0;     ///< returns outside lidar.min_range_m / max_range_m
    std::uint64_t bad_gps_time = 0;     ///< packets whose GPS time was beyond an hour (stamped on arrival)
    /// revolutions dropped unfinished: the packets stopped for more than lidar.max_packet_gap_ms
    std::uint64_t stale_revolutions = 0;
  };
  [[nodiscard]] virtual FrontEndCounts front_end_counts() const = 0;
  /// End of input: true when a final partial revolution is ready.
  [[nodiscard]] virtual bool flush() = 0;
  /// The revolution completed by the last assemble() / flush().
  [[nodiscard]] virtual ScanView scan() const = 0;
};

/// Grid, features and MRF (terrain area): a scan into a classified grid and per-point codes.
class TerrainStage {
 public:
  virtual ~TerrainStage() = default;
  /// `point_labels` has room for scan.count codes (DESIGN.md "Per-point output").
  virtual void classify(const ScanView& scan, LabelGrid& grid, std::uint8_t* point_labels) = 0;
  [[nodiscard]] virtual GridGeometry geometry() const = 0;
  /// What the last scan left out or did not fit (for the pipeline's counters).
  [[nodiscard]] virtual TerrainScanCounts last_counts() const { return {}; }
  /// The moving-object tracker after the last scan (tracking.enabled), else nullptr: its
  /// tracks, trails and predictions for the outputs (valid until the next classify()).
  [[nodiscard]] virtual const tracking::Tracker* tracker() const { return nullptr; }
  /// fn(index) once on each helper thread the stage started (the sampler's workers), so that
  /// they can take the real-time settings of the thread that runs the stage.
  virtual void on_worker_threads(const std::function<void(int)>& fn) { (void)fn; }
};

/// What the planner asks of the vehicle (before the safety monitor and framing).
struct PlanResult {
  bool ok = false;          ///< an admissible path was found; false: stop
  float speed_mps = 0.0F;
  float steering_deg = 0.0F;
  vehicle::DriveMode mode = vehicle::DriveMode::Stop;  ///< default: stop the vehicle
  int template_index = -1;
  int admissible = 0;       ///< first-level templates free of Obstacle cells and moving objects
  int moving_objects = 0;   ///< moving tracks the planner kept clear of
  int moving_ignored = 0;   ///< moving tracks beyond what it holds (counted, not used)
  int moving_refused = 0;   ///< templates free of Obstacle cells refused for a moving object
  int unseen_refused = 0;   ///< templates free of Obstacle cells refused as mostly Unknown
};

/// Planner over the classified grid (vehicle area, thesis 4.7).
class PlannerStage {
 public:
  virtual ~PlannerStage() = default;
  /// `tracker`: the terrain stage's moving-object tracker after this scan (tracking.enabled),
  /// else nullptr; its moving tracks' predicted paths are kept clear of (planner.avoid_moving).
  virtual void plan(const LabelGrid& grid, const ScanView& scan, const tracking::Tracker* tracker,
                    PlanResult& out) = 0;
};

/// Inputs of one command period.
struct CommandInput {
  const PlanResult* plan = nullptr;  ///< the newest scan's plan (ok = false without a planner)
  std::int64_t now_ns = 0;      ///< safety clock: CLOCK_MONOTONIC live, the capture's in replay
  /// When the scan's data arrived, on the safety clock (live: the arrival of its last packet;
  /// replay: its capture time): the lidar's age counts from here, not from when the pipeline
  /// got round to it, so a lagging pipeline cannot make old data look fresh.
  std::int64_t scan_arrival_ns = 0;
  std::int64_t stamp_ns = 0;    ///< frame stamp: 0 = the bus's wall clock; replay: capture time
  bool deadline_missed = false; ///< the scan's end-to-end deadline was already exceeded
  double plan_time_ms = 0.0;
};

/// Safety monitor + DriveCommand / Status frames onto the vehicle bus (vehicle area). The
/// command goes out at once; between scans the perception thread calls idle() every command
/// period so that stop frames with fresh counters keep flowing (the vehicle never sees silence).
class CommandStage {
 public:
  virtual ~CommandStage() = default;
  /// What the vehicle bus counted (sent frames, the error frames it reported) as of the last
  /// send / idle.
  [[nodiscard]] virtual const hal::CanBusStats& bus_stats() const = 0;
  /// After a scan's plan. Writes the DriveCommand payload (8 bytes) into `payload`; returns 8
  /// when the bus took it, -1 when it refused it.
  virtual int send(const CommandInput& in, std::uint8_t* payload) = 0;
  /// A scan was skipped for backlog: no plan went out for it, a deadline miss for the safety
  /// monitor's run of consecutive misses.
  virtual void scan_dropped() = 0;
  /// When the safety monitor's next timeout trips (vehicle::SafetyMonitor::next_timeout_ns,
  /// on the clock of send's now_ns): a frame then carries the stop without waiting a period.
  [[nodiscard]] virtual std::int64_t next_timeout_ns() const = 0;
  /// A command period without a new scan. Same return as send().
  virtual int idle(std::int64_t now_ns, std::int64_t stamp_ns) = 0;
  /// Last words: one stop frame, system-OK low. Same return as send().
  virtual int shutdown(std::int64_t now_ns, std::int64_t stamp_ns) = 0;
  /// Command period (can.period_ms), ns.
  [[nodiscard]] virtual std::int64_t period_ns() const = 0;
  /// The ground-speed pulse line (gpio.speed_pulse_line) as polled by the last send / idle:
  /// edges counted so far and when; false without one.
  [[nodiscard]] virtual bool speed_pulses(std::uint64_t& /*edges*/, std::int64_t& /*polled_ns*/) const {
    return false;
  }
  /// The pulse line's trouble as of the last poll: reads that came back with the kernel's whole
  /// event queue (edges behind them may be lost) and failed reads; false without a line.
  [[nodiscard]] virtual bool pulse_faults(std::uint64_t& /*queue_full*/, std::uint64_t& /*read_errors*/) const {
    return false;
  }
};

struct Stages {
  std::unique_ptr<LidarFrontEnd> front_end;
  std::unique_ptr<TerrainStage> terrain;
  std::unique_ptr<PlannerStage> planner;
  std::unique_ptr<CommandStage> command;
  std::vector<std::string> present;  ///< names of the stages in this build
  std::vector<std::string> absent;   ///< names of the stages missing, with why
};

}  // namespace terraind::daemon
