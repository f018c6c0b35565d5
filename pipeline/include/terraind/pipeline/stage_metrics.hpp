// Stage timing and pipeline counters (STYLE.md habit 8: an RAII scope timer into preallocated
// histograms; deadline misses per stage and end to end).
//
// Threading: each histogram and counter has ONE writer (the perception thread, or the rx thread
// for the rx counters) and any number of readers (the telemetry thread). Writers use relaxed
// load + store on std::atomic (no read-modify-write, no lock); readers see a value that may lag
// by a sample, which is all a metrics page needs.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <string_view>

namespace terraind {

/// Monotonic wall clock (CLOCK_MONOTONIC), ns. The clock of packet arrival stamps and deadlines.
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
/// CPU time consumed by the calling thread (CLOCK_THREAD_CPUTIME_ID), ns.
[[nodiscard]] inline std::int64_t thread_cpu_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Single-writer counter: relaxed load + store, readable from any thread.
class Counter {
 public:
  void add(std::uint64_t n = 1) noexcept {
    v_.store(v_.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  }
  void set(std::uint64_t n) noexcept { v_.store(n, std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t get() const noexcept { return v_.load(std::memory_order_relaxed); }

 private:
  std::atomic<std::uint64_t> v_{0};
};

/// A real-valued gauge: one writer, any number of readers (std::atomic<double> is lock-free
/// on the targets the daemon runs on; checked below).
class RealGauge {
 public:
  explicit RealGauge(double v = 0.0) noexcept : v_(v) {}
  void set(double v) noexcept { v_.store(v, std::memory_order_relaxed); }
  [[nodiscard]] double get() const noexcept { return v_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> v_{0.0};
  static_assert(std::atomic<double>::is_always_lock_free, "a real-time thread sets this gauge");
};

/// Log-bucketed histogram of durations, fixed storage (no allocation after construction).
/// Bucket b covers (lo(b-1), lo(b)] with lo(b) = 1 us * 2^(b / 8): 8 buckets per octave, so a
/// quantile is resolved to within 9 %; bucket 0 holds everything up to 1 us, the last one
/// everything above 2^(191/8) us (about 15 s).
class DurationHistogram {
 public:
  static constexpr int kBuckets = 192;
  static constexpr int kPerOctave = 8;

  void record(std::int64_t ns) noexcept;
  [[nodiscard]] std::uint64_t count() const noexcept { return count_.get(); }
  [[nodiscard]] std::uint64_t sum_ns() const noexcept { return sum_ns_.get(); }
  [[nodiscard]] std::int64_t max_ns() const noexcept {
    return static_cast<std::int64_t>(max_ns_.get());
  }
  /// The q-quantile (0..1) in ns: the upper edge of the bucket holding it, capped at the largest
  /// sample seen. 0 when empty.
  [[nodiscard]] std::int64_t quantile_ns(double q) const noexcept;
  /// Upper edge of bucket b, ns.
  [[nodiscard]] static std::int64_t bucket_upper_ns(int b) noexcept;
  [[nodiscard]] static int bucket_of(std::int64_t ns) noexcept;

 private:
  std::array<Counter, kBuckets> buckets_{};
  Counter count_;
  Counter sum_ns_;
  Counter max_ns_;
};

/// Stages of the per-scan pipeline, in order. `EndToEnd` is the scan's last packet arrival to
/// the drive command leaving (DESIGN.md "What it does").
enum class Stage : int { Decode = 0, Assemble, Classify, Plan, Command, EndToEnd };
inline constexpr int kNumStages = 6;
[[nodiscard]] std::string_view stage_name(Stage s) noexcept;

/// Timing of one stage: wall and CPU histograms, its budget and how often it overran.
struct StageStats {
  DurationHistogram wall;
  DurationHistogram cpu;
  std::int64_t budget_ns = 0;   ///< a sample above this (wall) is a deadline miss; 0 = none
  Counter misses;
  /// Whether this stage exists in this build / configuration (absent stages are reported).
  std::atomic<bool> present{false};

  /// Records one sample; returns true when it missed the budget.
  bool record(std::int64_t wall_ns, std::int64_t cpu_ns) noexcept {
    wall.record(wall_ns);
    cpu.record(cpu_ns);
    if (budget_ns > 0 && wall_ns > budget_ns) {
      misses.add();
      return true;
    }
    return false;
  }
};

/// Adds up wall and CPU time over several scopes (e.g. decoding every packet of a scan) and
/// records the total as one sample.
struct StageAccumulator {
  std::int64_t wall_ns = 0;
  std::int64_t cpu_ns = 0;
  bool commit(StageStats& s) noexcept {
    const bool miss = s.record(wall_ns, cpu_ns);
    wall_ns = cpu_ns = 0;
    return miss;
  }
};

/// RAII scope timer: wall (CLOCK_MONOTONIC) and CPU (CLOCK_THREAD_CPUTIME_ID) time of a scope,
/// added to an accumulator or recorded into a stage on destruction.
class ScopeTimer {
 public:
  explicit ScopeTimer(StageStats& s) noexcept : stats_(&s) { start(); }
  explicit ScopeTimer(StageAccumulator& a) noexcept : accum_(&a) { start(); }
  ScopeTimer(const ScopeTimer&) = delete;
  ScopeTimer& operator=(const ScopeTimer&) = delete;
  ~ScopeTimer() {
    const std::int64_t wall = monotonic_ns() - wall0_;
    const std::int64_t cpu = thread_cpu_ns() - cpu0_;
    if (accum_ != nullptr) {
      accum_->wall_ns += wall;
      accum_->cpu_ns += cpu;
    } else {
      (void)stats_->record(wall, cpu);
    }
  }

 private:
  void start() noexcept {
    wall0_ = monotonic_ns();
    cpu0_ = thread_cpu_ns();
  }
  StageStats* stats_ = nullptr;
  StageAccumulator* accum_ = nullptr;
  std::int64_t wall0_ = 0;
  std::int64_t cpu0_ = 0;
};

/// Why a datagram did not become points. received = decoded + sum of dropped[reason].
enum class DropReason : int {
  RingFull = 0,   ///< the packet ring was full (rx side)
  Oversized,      ///< longer than a packet slot (rx side)
  NotLidar,       ///< not a data packet of the configured sensor (wrong size / port)
  Malformed,      ///< the decoder rejected it
  NoDecoder,      ///< no decoding stage in this build: counted, never turned into points
  Late,           ///< decoded, but at or behind the last packet assembled: a duplicate or
                  ///< a packet overtaken on the way (ScanStats::late_or_duplicate)
  OtherSender,    ///< from another source address than lidar.source_address (rx side)
};
inline constexpr int kNumDropReasons = 7;
[[nodiscard]] std::string_view drop_reason_name(DropReason r) noexcept;

/// The egomotion EKF's serial inputs (docs/egomotion.md "In the daemon").
/// Lidar: its position packets' $GPRMC; Radar: the ground-speed pulses (gpio.speed_pulse_line).
enum class NavSensor : int { Imu = 0, Gps, Lidar, Radar };
inline constexpr int kNumNavSensors = 4;
[[nodiscard]] std::string_view nav_sensor_name(NavSensor s) noexcept;

/// One serial reader's counts, written by its thread alone. Nothing is lost uncounted:
/// messages = measurements' sources; ring_full counts measurements dropped because the ring to
/// the egomotion thread was full; bad counts messages or sentences refused by the parser.
struct NavSensorMetrics {
  Counter bytes;
  Counter messages;       ///< Xbus messages / NMEA sentences parsed
  Counter measurements;   ///< measurements pushed to the ring
  Counter ring_full;      ///< measurements dropped: the ring was full
  Counter bad;            ///< checksum failures, malformed or oversize messages (dropped)
  Counter unused;         ///< good messages holding nothing the EKF uses (other MIDs, sentences)
  Counter read_errors;    ///< failed reads of the port
  Counter reconnects;     ///< times the lost port was opened again (NavReader)
  Counter port_lost;      ///< gauge: 1 while the port is lost and not open again, else 0
  Counter clock_restarts; ///< the device's clock went back (ClockAnchor)
};

/// The EKF's input outcomes by kind (egomotion::EkfInput x EkfStatus), mirrored from the
/// filter's own counts by the perception thread after each scan.
inline constexpr int kNumEkfInputs = 5;
inline constexpr int kNumEkfOutcomes = 5;

/// Everything the status endpoint, metrics.json and the watchdog read.
struct PipelineMetrics {
  // rx thread writes these two groups' RingFull / Oversized / OtherSender and `received`;
  // each Counter has one writer thread.
  Counter packets_received;
  std::array<Counter, kNumDropReasons> packets_dropped{};
  Counter socket_errors;        ///< failed reads of the lidar sockets (rx thread; it pauses 10 ms)
  Counter kernel_drops;         ///< datagrams the kernel dropped before the socket (SO_RXQ_OVFL):
                                ///< never received, so outside received = decoded + dropped
  // perception thread writes the rest.
  Counter packets_decoded;      ///< decoded and assembled into a revolution
  Counter packets_lost;         ///< set per scan: packets never received, from azimuth gaps (estimated)
  Counter revolutions_stale;    ///< set per scan: revolutions dropped unfinished after a packet gap
  Counter azimuth_resyncs;      ///< set per scan: times the azimuth went back and the assembler followed it
  Counter blocks_bad_id;        ///< set per scan: blocks of decoded packets dropped for their id
  Counter blocks_bad_azimuth;   ///< ... for an azimuth above 36000
  Counter returns_out_of_range; ///< set per scan: returns outside lidar.min_range_m / max_range_m
  Counter packets_bad_gps_time; ///< set per scan: packets stamped on arrival, their GPS time beyond an hour
  Counter packets_position;     ///< position packets taken as GPS input (egomotion.lidar_gps):
                                ///< received = decoded + position + dropped
  Counter scans_total;          ///< scans that completed the pipeline
  Counter scans_dropped;        ///< whole scans skipped because work piled up
  Counter commands_total;       ///< drive commands that left
  Counter commands_failed;      ///< drive commands the bus back-end refused
  Counter points_truncated;     ///< points beyond the per-scan buffers (scan cut there)
  Counter points_self_filtered; ///< points inside lidar.self_filter (the vehicle itself)
  Counter points_bad_intensity; ///< returns with an intensity outside 0-1e6 or NaN, left out of the grid
  Counter points_beyond_range;  ///< returns over 1 km out along an axis, left out of the grid
  Counter scans_intensity_mismatch;  ///< scans whose mean intensity the model was not trained for
  Counter scans_intensity_rescaled;  ///< ... classified with their intensities rescaled (features.intensity_mismatch)
  /// The last scan's intensity rescale factor (1: not rescaled; features.intensity_rescale_scans).
  RealGauge intensity_rescale{1.0};
  Counter egomotion_matched;    ///< scans registered to the previous one (egomotion.source icp)
  Counter egomotion_lost;       ///< scans whose motion was not found or not believed: memory forgotten
  Counter carried_cells;        ///< cells of the last grid holding a label carried from earlier scans
  Counter disputed_cells;       ///< cells of the last grid the annealing runs disagreed on (mrf.runs > 1)
  Counter sampler_threads;      ///< threads the last scan's sampler ran on (mrf.pool_min_cells, pool_choose_scans)
  Counter egomotion_ekf_guesses;  ///< scans whose ICP started from the EKF's prediction
  Counter egomotion_unconstrained;  ///< registered scans whose motion along a corridor is the guess's
  // tracking.enabled (set from the tracker's own counts after each scan)
  Counter detections;           ///< object candidates (vehicle / pedestrian shaped) seen
  Counter tracks_started;
  Counter tracks_confirmed;     ///< tracks shown to move (thesis 5.1.4)
  Counter tracks_lost;          ///< moving tracks no longer seen (their trails kept)
  Counter tracks_refused;       ///< candidates not tracked: no slot (tracking.max_tracks)
  Counter tracking_resets;      ///< everything forgotten: egomotion lost or a gap
  Counter tracks_active;        ///< gauge: tracks now
  Counter tracks_moving;        ///< gauge: of which moving
  Counter trails_lost;          ///< gauge: trails of lost moving tracks kept
  // the planner and moving objects (planner.avoid_moving)
  Counter plan_moving_objects;  ///< gauge: moving tracks the last plan kept clear of
  Counter plan_moving_ignored;  ///< moving tracks beyond the planner's table, left out
  Counter plan_moving_refused;  ///< templates free of Obstacle cells refused for a moving object
  Counter plan_moving_stops;    ///< plans without a template where moving objects refused some
  // the vehicle bus's reports (error frames, receive trouble), set after every command
  Counter can_error_frames;
  Counter can_bus_off;
  Counter can_error_passive;
  Counter can_tx_timeouts;
  Counter can_no_ack;
  Counter can_rx_dropped;
  Counter can_receive_errors;
  Counter plan_unseen_refused;  ///< templates free of Obstacle cells refused as mostly Unknown
  Counter plan_unseen_stops;    ///< plans without a template where some were refused as unseen
  std::array<std::array<Counter, kNumEkfOutcomes>, kNumEkfInputs> ekf_inputs{};
  std::array<NavSensorMetrics, kNumNavSensors> nav{};  ///< each written by its reader thread
  Counter grids_published;      ///< grids handed to telemetry
  Counter grids_overwritten;    ///< handed over before telemetry took the previous one
  Counter miss_run_current;     ///< consecutive end-to-end misses, now
  Counter miss_run_longest;     ///< longest run of consecutive end-to-end misses
  std::atomic<std::int64_t> last_scan_done_ns{0};  ///< monotonic time the last scan finished
  // telemetry thread writes this one.
  Counter status_accept_errors; ///< failed accepts of the status endpoint (each retried)
  Counter status_clients_refused; ///< connections closed at once: status.max_clients were open
  std::array<StageStats, kNumStages> stages{};

  [[nodiscard]] StageStats& stage(Stage s) noexcept { return stages[static_cast<std::size_t>(s)]; }
  [[nodiscard]] const StageStats& stage(Stage s) const noexcept {
    return stages[static_cast<std::size_t>(s)];
  }
  [[nodiscard]] Counter& dropped(DropReason r) noexcept {
    return packets_dropped[static_cast<std::size_t>(r)];
  }
  [[nodiscard]] std::uint64_t dropped_total() const noexcept {
    std::uint64_t n = 0;
    for (const auto& c : packets_dropped) n += c.get();
    return n;
  }
  /// Records one end-to-end sample and keeps the consecutive-miss runs.
  void record_end_to_end(std::int64_t wall_ns, std::int64_t cpu_ns) noexcept {
    if (stage(Stage::EndToEnd).record(wall_ns, cpu_ns)) {
      add_to_miss_run();
    } else {
      miss_run_current.set(0);
    }
  }
  /// A scan skipped whole (scans_dropped): it got no command, so it missed its deadline too.
  /// No time sample: it has no end-to-end time.
  void record_end_to_end_dropped() noexcept {
    stage(Stage::EndToEnd).misses.add();
    add_to_miss_run();
  }

 private:
  void add_to_miss_run() noexcept {
    miss_run_current.add();
    if (miss_run_current.get() > miss_run_longest.get()) miss_run_longest.set(miss_run_current.get());
  }
};

}  // namespace terraind
