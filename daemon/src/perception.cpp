#include "terraind/daemon/perception.hpp"

#include "terraind/pipeline/vehicle/safety.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace terraind::daemon {

namespace {
std::int64_t ms_to_ns(double ms) { return static_cast<std::int64_t>(std::llround(ms * 1e6)); }

GridGeometry geometry_of(const config::Config& cfg, const Stages& stages) {
  return stages.terrain ? stages.terrain->geometry()
                        : GridGeometry::from_size(cfg.grid.size_m, cfg.grid.cell_m);
}
}  // namespace

GridSnapshot Perception::snapshot_prototype(const config::Config& cfg, const Stages& stages) {
  GridSnapshot s;
  s.geometry = geometry_of(cfg, stages);
  s.cells.assign(static_cast<std::size_t>(s.geometry.num_cells()), 0);
  if (cfg.tracking.enabled) s.tracks.resize(static_cast<std::size_t>(cfg.tracking.max_tracks));
  return s;
}

Perception::Perception(const config::Config& cfg, Stages stages, PipelineMetrics& metrics,
                       RtLog& log, TripleBuffer<GridSnapshot>* grids, ScanObserver* observer,
                       bool capture_clock)
    : stages_(std::move(stages)),
      m_(metrics),
      log_(log),
      grids_(grids),
      observer_(observer),
      max_backlog_scans_(cfg.pipeline.max_backlog_scans),
      capture_clock_(capture_clock),
      deadline_ns_(ms_to_ns(cfg.pipeline.deadline_ms)),
      grid_(geometry_of(cfg, stages_)),
      point_labels_(kMaxScanPoints, 0) {
  const auto& b = cfg.pipeline.stage_budget;
  m_.stage(Stage::Decode).budget_ns = ms_to_ns(b.decode_ms);
  m_.stage(Stage::Assemble).budget_ns = ms_to_ns(b.assemble_ms);
  m_.stage(Stage::Classify).budget_ns = ms_to_ns(b.classify_ms);
  m_.stage(Stage::Plan).budget_ns = ms_to_ns(b.plan_ms);
  m_.stage(Stage::Command).budget_ns = ms_to_ns(b.command_ms);
  m_.stage(Stage::EndToEnd).budget_ns = ms_to_ns(cfg.pipeline.deadline_ms);
  m_.stage(Stage::Decode).present = stages_.front_end != nullptr;
  m_.stage(Stage::Assemble).present = stages_.front_end != nullptr;
  m_.stage(Stage::Classify).present = stages_.terrain != nullptr;
  m_.stage(Stage::Plan).present = stages_.planner != nullptr;
  m_.stage(Stage::Command).present = stages_.command != nullptr;
  m_.stage(Stage::EndToEnd).present = true;
}

void Perception::set_nav_ring(NavRing& ring, const config::Config& cfg) {
  if (cfg.egomotion.lidar_gps) {
    lidar_gps_ = std::make_unique<LidarGpsDecoder>(cfg.egomotion.gps);
    lidar_gps_sink_ = std::make_unique<RingSink>(ring, m_.nav[static_cast<std::size_t>(NavSensor::Lidar)]);
    position_port_ = cfg.lidar.position_port;
  }
  if (cfg.egomotion.radar_pulses_per_m > 0.0) {
    radar_ = std::make_unique<egomotion::PulseSpeed>(cfg.egomotion.radar_pulses_per_m, cfg.egomotion.radar_window_s);
    radar_sink_ = std::make_unique<RingSink>(ring, m_.nav[static_cast<std::size_t>(NavSensor::Radar)]);
    radar_sigma_mps_ = cfg.egomotion.radar_sigma_mps;
  }
}

void Perception::poll_radar() {
  std::uint64_t edges = 0;
  std::int64_t t = 0;
  double v = 0.0;
  if (!radar_ || !stages_.command || !stages_.command->speed_pulses(edges, t)) return;
  NavSensorMetrics& rm = m_.nav[static_cast<std::size_t>(NavSensor::Radar)];
  std::uint64_t queue_full = 0, read_errors = 0;
  if (stages_.command->pulse_faults(queue_full, read_errors)) {
    rm.bad.set(queue_full);  // edges possibly lost: the kernel's queue was full when read
    rm.read_errors.set(read_errors);
  }
  if (radar_->update(edges, t, v)) {
    rm.messages.add();
    radar_sink_->put({egomotion::NavKind::Speed, t, {v, 0.0, 0.0}, radar_sigma_mps_, 0.0});
  }
}

void Perception::on_packet(const hal::Datagram& d, std::int64_t arrival_mono_ns,
                           std::size_t backlog_packets) {
  if (lidar_gps_ && d.dst_port == position_port_ && d.size == hal::kPositionPacketBytes) {
    lidar_gps_->feed(d, *lidar_gps_sink_, m_.nav[static_cast<std::size_t>(NavSensor::Lidar)]);
    m_.packets_position.add();
    return;
  }
  LidarFrontEnd* fe = stages_.front_end.get();
  if (fe == nullptr) {
    // Without a decoder no datagram becomes points; each is counted, none is faked.
    m_.dropped(DropReason::NoDecoder).add();
    return;
  }
  LidarFrontEnd::PacketResult r;
  {
    ScopeTimer t(decode_acc_);
    r = fe->decode(d);
  }
  if (r == LidarFrontEnd::PacketResult::NotLidar) {
    m_.dropped(DropReason::NotLidar).add();
    return;
  }
  if (r == LidarFrontEnd::PacketResult::Malformed) {
    m_.dropped(DropReason::Malformed).add();
    return;
  }
  LidarFrontEnd::AssembleResult a;
  {
    ScopeTimer t(assemble_acc_);
    a = fe->assemble();
  }
  if (a == LidarFrontEnd::AssembleResult::Late) {
    m_.dropped(DropReason::Late).add();
    return;
  }
  m_.packets_decoded.add();
  ++packets_in_scan_;
  // The packet that completes a revolution is the first one past the cut angle: its arrival is
  // within one packet period (0.55 ms on an HDL-32E) of the revolution's last packet.
  if (a == LidarFrontEnd::AssembleResult::Revolution) scan_complete(arrival_mono_ns, backlog_packets);
}

void Perception::scan_complete(std::int64_t arrival_mono_ns, std::size_t backlog_packets) {
  const std::int64_t front_cpu = decode_acc_.cpu_ns + assemble_acc_.cpu_ns;
  (void)decode_acc_.commit(m_.stage(Stage::Decode));
  (void)assemble_acc_.commit(m_.stage(Stage::Assemble));
  last_scan_packets_ = packets_in_scan_;
  packets_in_scan_ = 0;
  note_front_end();
  const std::uint64_t allowed =
      static_cast<std::uint64_t>(max_backlog_scans_) * std::max<std::uint64_t>(last_scan_packets_, 1);
  if (backlog_packets > allowed) {
    // Work piled up: skip this revolution whole, catch up with the sensor. No command goes
    // out for it: an end-to-end deadline miss as well.
    m_.scans_dropped.add();
    m_.record_end_to_end_dropped();
    if (stages_.command) stages_.command->scan_dropped();
    if (scan_drops_logged_++ % 100 == 0) {
      log_.log(LogLevel::Warn, "scan %llu dropped: %zu packets waiting (more than %d scans)",
               static_cast<unsigned long long>(stages_.front_end->scan().index), backlog_packets,
               max_backlog_scans_);
    }
    return;
  }
  run_scan(stages_.front_end->scan(), arrival_mono_ns, front_cpu);
}

void Perception::on_scan(const ScanView& scan, std::int64_t arrival_mono_ns) {
  run_scan(scan, arrival_mono_ns, 0);
}

void Perception::note_front_end() {
  const LidarFrontEnd::FrontEndCounts c = stages_.front_end->front_end_counts();
  m_.packets_lost.set(c.lost_packets);
  m_.azimuth_resyncs.set(c.azimuth_resyncs);
  if (c.stale_revolutions != m_.revolutions_stale.get()) {
    log_.log(LogLevel::Warn,
             "lidar packets stopped for more than lidar.max_packet_gap_ms with a revolution open: "
             "it was dropped, not completed with the packets that came back (%llu so far)",
             static_cast<unsigned long long>(c.stale_revolutions));
    m_.revolutions_stale.set(c.stale_revolutions);
  }
  m_.blocks_bad_id.set(c.bad_block_id);
  m_.blocks_bad_azimuth.set(c.bad_azimuth);
  m_.returns_out_of_range.set(c.out_of_range);
  m_.packets_bad_gps_time.set(c.bad_gps_time);
}

void Perception::finish(std::int64_t now_mono_ns) {
  if (!stages_.front_end) return;
  if (stages_.front_end->flush()) scan_complete(now_mono_ns, 0);
  note_front_end();
}

std::int64_t Perception::idle(std::int64_t now_mono_ns) {
  if (!stages_.command) return now_mono_ns + 1'000'000'000;
  // Never spin: a command period under 5 ms would be a configuration error.
  const std::int64_t period = std::max<std::int64_t>(stages_.command->period_ns(), 5'000'000);
  // A frame every command period; and one as soon as the newest scan or plan goes stale (a
  // timeout that trips after the last frame), so a command period longer than the safety
  // timeouts (can.period_ms) cannot delay the stop. (Replay's capture clock sends no idle frames.)
  const std::int64_t timeout = capture_clock_ ? vehicle::SafetyMonitor::kNoTimeout : stages_.command->next_timeout_ns();
  const bool pending = timeout > last_command_mono_ns_ && timeout != vehicle::SafetyMonitor::kNoTimeout;
  if (now_mono_ns - last_command_mono_ns_ >= period || (pending && now_mono_ns >= timeout)) {
    // Not timed into the per-scan stage histograms: no scan goes with it.
    count_command(stages_.command->idle(now_mono_ns, 0));
    poll_radar();
    last_command_mono_ns_ = now_mono_ns;
    return last_command_mono_ns_ + period;
  }
  const std::int64_t next = last_command_mono_ns_ + period;
  return pending ? std::min(next, timeout) : next;
}

void Perception::shutdown(std::int64_t now_mono_ns) {
  if (!stages_.command) return;
  const int r = capture_clock_ ? stages_.command->shutdown(last_stamp_ns_,
                                                          std::max<std::int64_t>(last_stamp_ns_, 1))
                              : stages_.command->shutdown(now_mono_ns, 0);
  count_command(r);
}

void Perception::note_bus() {
  const hal::CanBusStats& b = stages_.command->bus_stats();
  if (b.bus_off + b.error_passive != m_.can_bus_off.get() + m_.can_error_passive.get()) {
    log_.log(LogLevel::Error,
             "vehicle bus trouble: %llu bus-off and %llu error-passive / warning reports so far "
             "(the Status frame's bus-error reason is set)",
             static_cast<unsigned long long>(b.bus_off), static_cast<unsigned long long>(b.error_passive));
  }
  m_.can_error_frames.set(b.error_frames);
  m_.can_bus_off.set(b.bus_off);
  m_.can_error_passive.set(b.error_passive);
  m_.can_tx_timeouts.set(b.tx_timeouts);
  m_.can_no_ack.set(b.no_ack);
  m_.can_rx_dropped.set(b.rx_dropped);
  m_.can_receive_errors.set(b.receive_errors);
}

void Perception::count_command(int result) {
  note_bus();
  if (result >= 0) {
    m_.commands_total.add();
    return;
  }
  m_.commands_failed.add();
  const std::uint64_t n = m_.commands_failed.get();
  if (n == 1 || n % 100 == 0) {
    log_.log(LogLevel::Error,
             "drive command not sent: the vehicle bus refused it (%llu so far; "
             "terraind_commands_failed_total)",
             static_cast<unsigned long long>(n));
  }
}

void Perception::run_scan(const ScanView& scan_in, std::int64_t arrival_mono_ns,
                          std::int64_t front_cpu_ns) {
  const std::int64_t cpu0 = thread_cpu_ns();
  ScanView scan = scan_in;
  if (scan.overflow != 0) m_.points_truncated.add(scan.overflow);
  if (scan.count > kMaxScanPoints) {
    m_.points_truncated.add(scan.count - kMaxScanPoints);
    scan.count = kMaxScanPoints;
  }
  ScanResult res;
  res.scan = &scan;
  PlanResult cmd;  // default: stop (speed 0, mode 0)
  if (stages_.terrain) {
    {
      ScopeTimer t(m_.stage(Stage::Classify));
      stages_.terrain->classify(scan, grid_, point_labels_.data());
    }
    const TerrainScanCounts counts = stages_.terrain->last_counts();
    m_.points_self_filtered.add(counts.self_filtered);
    m_.points_bad_intensity.add(counts.bad_intensity);
    m_.points_beyond_range.add(counts.beyond_range);
    if (counts.egomotion == egomotion::MotionStatus::Lost) {
      // Said on the first loss and every 100th after it; counted every time. A partial
      // revolution (the last of a replay, or one cut short when the sensor stops) covers too
      // little of the turn to register against a whole one: expected, so not a warning.
      if (m_.egomotion_lost.get() % 100 == 0) {
        log_.log(scan.partial ? LogLevel::Info : LogLevel::Warn,
                 "scan %llu%s: egomotion lost (registration failed or implausible): "
                 "the carried-over classification is forgotten",
                 static_cast<unsigned long long>(scan.index), scan.partial ? " (a partial revolution)" : "");
      }
      m_.egomotion_lost.add();
    } else if (counts.egomotion == egomotion::MotionStatus::Ok) {
      m_.egomotion_matched.add();
    }
    m_.carried_cells.set(static_cast<std::uint64_t>(counts.carried_cells));
    m_.disputed_cells.set(static_cast<std::uint64_t>(counts.disputed_cells));
    m_.sampler_threads.set(static_cast<std::uint64_t>(counts.sampler_threads));
    if (counts.pool_choice) {
      const terrain::PoolChoice& p = *counts.pool_choice;
      log_.log(LogLevel::Info,
               "sampler: MRF stage p90 %.3f ms on one thread, %.3f ms on %d (medians %.3f, %.3f; %d scans each): "
               "%d thread%s from now on",
               static_cast<double>(p.p90_ms[0]), static_cast<double>(p.p90_ms[1]), p.pool_threads,
               static_cast<double>(p.median_ms[0]), static_cast<double>(p.median_ms[1]), p.scans, p.threads,
               p.threads == 1 ? "" : "s");
    }
    if (counts.ekf_guess) m_.egomotion_ekf_guesses.add();
    if (counts.egomotion_unconstrained) m_.egomotion_unconstrained.add();
    if (counts.tracking) {
      const tracking::TrackerStats& t = *counts.tracking;
      m_.detections.set(t.detections);
      m_.tracks_started.set(t.tracks_started);
      m_.tracks_confirmed.set(t.tracks_confirmed);
      m_.tracks_lost.set(t.tracks_lost);
      m_.tracks_refused.set(t.tracks_refused);
      m_.tracking_resets.set(t.resets);
      m_.tracks_active.set(static_cast<std::uint64_t>(t.active));
      m_.tracks_moving.set(static_cast<std::uint64_t>(t.moving));
      m_.trails_lost.set(static_cast<std::uint64_t>(t.lost_trails));
    }
    if (counts.has_ekf) {
      for (std::size_t k = 0; k < counts.ekf_inputs.size(); ++k) {
        for (std::size_t o = 0; o < counts.ekf_inputs[k].size(); ++o) m_.ekf_inputs[k][o].set(counts.ekf_inputs[k][o]);
      }
    }
    m_.points_truncated.add(counts.dropped);
    m_.intensity_rescale.set(static_cast<double>(counts.intensity_rescale));
    if (counts.intensity_mismatch) {
      // Said on the first such scan and every 100th after it; counted every time.
      if (m_.scans_intensity_mismatch.get() % 100 == 0) {
        char what[96] = "";
        if (counts.intensity_dropped) {
          std::snprintf(what, sizeof what, "; classified without its intensity features");
        } else if (counts.intensity_rescale_scans > 0) {
          std::snprintf(what, sizeof what, "; classified with its intensities times %.4g (mean of %d scan%s)",
                        static_cast<double>(counts.intensity_rescale), counts.intensity_rescale_scans,
                        counts.intensity_rescale_scans == 1 ? "" : "s");
        }
        log_.log(LogLevel::Warn,
                 "scan %llu: mean intensity %.3g is outside the feature model's intensity range "
                 "(set features.intensity_scale, or use a model for this sensor)%s",
                 static_cast<unsigned long long>(scan.index), static_cast<double>(counts.mean_intensity), what);
      }
      m_.scans_intensity_mismatch.add();
      if (counts.intensity_rescale_scans > 0) m_.scans_intensity_rescaled.add();
    }
    res.grid = &grid_;
    res.point_labels = point_labels_.data();
    res.tracker = stages_.terrain->tracker();
    if (stages_.planner) {
      ScopeTimer t(m_.stage(Stage::Plan));
      stages_.planner->plan(grid_, scan, res.tracker, cmd);
      m_.plan_moving_objects.set(static_cast<std::uint64_t>(cmd.moving_objects));
      m_.plan_moving_ignored.add(static_cast<std::uint64_t>(cmd.moving_ignored));
      m_.plan_moving_refused.add(static_cast<std::uint64_t>(cmd.moving_refused));
      if (!cmd.ok && cmd.moving_refused > 0) m_.plan_moving_stops.add();
      m_.plan_unseen_refused.add(static_cast<std::uint64_t>(cmd.unseen_refused));
      if (!cmd.ok && cmd.unseen_refused > 0) {
        // Said on the first such stop and every 100th after it: a blind, covered or failing
        // lidar looks like this (a grid of Unknown ahead). A partial revolution (the first or
        // last of a capture, one cut short) sees part of the turn only: expected, so info.
        if (m_.plan_unseen_stops.get() % 100 == 0) {
          log_.log(scan.partial ? LogLevel::Info : LogLevel::Warn,
                   "scan %llu%s: no path: %d templates free of obstacles run through more than "
                   "planner.max_unknown_share Unknown cells (%zu points in the scan)",
                   static_cast<unsigned long long>(scan.index), scan.partial ? " (a partial revolution)" : "",
                   cmd.unseen_refused, scan.count);
        }
        m_.plan_unseen_stops.add();
      }
      res.plan = &cmd;
    }
  }
  // Without a planner (or without a grid to plan on) the plan is "no path": the safety
  // monitor stops the vehicle (DESIGN.md step 7: stop when anything it depends on is missing).
  if (stages_.command) {
    ScopeTimer t(m_.stage(Stage::Command));
    CommandInput in;
    in.plan = &cmd;
    const std::int64_t now = monotonic_ns();
    in.now_ns = capture_clock_ ? scan.stamp_ns : now;
    in.scan_arrival_ns = capture_clock_ ? scan.stamp_ns
                         : (arrival_mono_ns > 0 ? std::min(arrival_mono_ns, now) : now);
    // A capture time of exactly 0 (a scan folder's first scan) goes out as 1 ns: the bus
    // back-ends read a 0 stamp as "stamp it with the wall clock now".
    in.stamp_ns = capture_clock_ ? std::max<std::int64_t>(scan.stamp_ns, 1) : 0;
    in.deadline_missed = !capture_clock_ && now - arrival_mono_ns > deadline_ns_;
    in.plan_time_ms = static_cast<double>(now - arrival_mono_ns) * 1e-6;
    res.command_bytes = stages_.command->send(in, payload_);
    poll_radar();
    res.command_payload = payload_;
    res.command_stamp_ns = scan.stamp_ns;
    count_command(res.command_bytes);
    last_command_mono_ns_ = now;
    last_stamp_ns_ = scan.stamp_ns;
  }
  const std::int64_t done_ns = monotonic_ns();
  m_.record_end_to_end(done_ns - arrival_mono_ns, thread_cpu_ns() - cpu0 + front_cpu_ns);
  m_.scans_total.add();
  m_.last_scan_done_ns.store(done_ns, std::memory_order_relaxed);

  if (grids_ != nullptr && res.grid != nullptr) {
    GridSnapshot& s = grids_->back();
    s.valid = true;
    s.scan_index = scan.index;
    s.stamp_ns = scan.stamp_ns;
    s.geometry = grid_.geometry;
    // Same size as the prototype: copies, never reallocates.
    std::transform(grid_.labels.begin(), grid_.labels.end(), s.cells.begin(),
                   [](Terrain t) { return static_cast<std::uint8_t>(t); });
    s.command = cmd;
    s.has_tracks = res.tracker != nullptr;
    s.track_count = 0;
    if (res.tracker != nullptr) {
      for (const tracking::Track& k : res.tracker->tracks()) {
        if (!k.moving || s.track_count == s.tracks.size()) continue;
        const egomotion::Pose2d p = res.tracker->current_pose(k);
        s.tracks[s.track_count++] = {k.id, k.cls, static_cast<float>(p.x_m), static_cast<float>(p.y_m),
                                     static_cast<float>(p.yaw_rad), static_cast<float>(k.speed()), k.length_m,
                                     k.width_m};
      }
    }
    if (grids_->publish()) m_.grids_overwritten.add();
    m_.grids_published.add();
  }
  if (observer_ != nullptr) observer_->on_scan_done(res);
}

}  // namespace terraind::daemon
