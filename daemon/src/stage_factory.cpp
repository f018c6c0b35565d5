// Builds the stages this build has (see stages.hpp): adapters from the capability areas' code
// to the pipeline's stage interfaces. A capability that has not landed is reported as absent
// with the reason; the pipeline runs without it and says so.
#include "terraind/daemon/stage_factory.hpp"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <span>
#include <stdexcept>
#include <thread>

#include "terraind/config/model_file.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/gpio.hpp"
#include "terraind/hal/vehicle_link.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/pipeline/planner/goal.hpp"
#include "terraind/pipeline/planner/planner.hpp"
#include "terraind/pipeline/scan_assembler.hpp"
#include "terraind/pipeline/vehicle/safety.hpp"
#include "terraind/pipeline/worker_pool.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::daemon {

namespace vd = hal::velodyne;

namespace {

/// lidar.max_scan_points, or the sensor's largest revolution; at most what the per-point
/// buffers of the perception stage hold.
std::size_t scan_capacity(const config::Config& c, vd::SensorModel model) {
  const std::size_t n =
      c.lidar.max_scan_points != 0 ? c.lidar.max_scan_points : vd::revolution_capacity(model);
  return std::min(n, Perception::kMaxScanPoints);
}

/// Velodyne decoder (hal/velodyne) + scan assembler (pipeline): datagrams -> revolutions.
class VelodyneFrontEnd final : public LidarFrontEnd {
 public:
  VelodyneFrontEnd(vd::SensorModel model, const vd::Calibration& cal, const config::Config& c)
      : decoder_(model, cal, decoder_config(c)),
        assembler_(assembler_config(c, model)),
        scan_(assembler_.make_scan()),
        packet_(std::make_unique<DecodedPacket>()),
        max_gap_ns_(static_cast<std::int64_t>(c.lidar.max_packet_gap_ms * 1e6)) {}

  PacketResult decode(const hal::Datagram& d) override {
    // Position packets (512 bytes, port 8308) and anything else that is not a data packet.
    if (d.size != vd::kDataPacketBytes) return PacketResult::NotLidar;
    const vd::DecodeStatus s = decoder_.decode(d.bytes.data(), d.size, d.arrival_ns, *packet_);
    if (s != vd::DecodeStatus::Ok) return PacketResult::Malformed;
    current_arrival_ns_ = d.arrival_ns;
    return PacketResult::Decoded;
  }
  AssembleResult assemble() override {
    if (last_taken_ns_ != 0 && current_arrival_ns_ - last_taken_ns_ > max_gap_ns_) {
      // The packets stopped (a network outage, a sensor reset) with a revolution open: the
      // packets coming back would complete it as if it were fresh, half of it seconds old.
      // Dropped and counted; the sensor's next revolution starts afresh.
      if (assembler_.flush(scan_)) ++stale_revolutions_;
    }
    const std::uint64_t late = assembler_.stats().late_or_duplicate;
    const bool done = assembler_.add(*packet_, scan_);
    const bool taken = assembler_.stats().late_or_duplicate == late;
    if (taken) last_taken_ns_ = current_arrival_ns_;
    if (done) {
      scan_stamp_ns_ = current_arrival_ns_;
      return AssembleResult::Revolution;
    }
    return taken ? AssembleResult::Taken : AssembleResult::Late;
  }
  [[nodiscard]] FrontEndCounts front_end_counts() const override {
    const vd::DecodeStats& d = decoder_.stats();
    return {assembler_.stats().lost_packets, assembler_.stats().azimuth_resyncs, d.bad_block_id,
            d.bad_azimuth, d.out_of_range, d.bad_gps_time, stale_revolutions_};
  }
  bool flush() override {
    const bool done = assembler_.flush(scan_);
    if (done) scan_stamp_ns_ = current_arrival_ns_;
    return done;
  }
  [[nodiscard]] ScanView scan() const override {
    return ScanView{scan_.points.data(), scan_.points.size(), scan_.index, scan_stamp_ns_,
                    scan_.partial(), scan_.overflow_points};
  }

 private:
  static vd::DecoderConfig decoder_config(const config::Config& c) {
    vd::DecoderConfig d;
    d.min_range_m = c.lidar.min_range_m;
    d.max_range_m = c.lidar.max_range_m;
    // Validated by the config loader (lidar.hdl64_return_mode).
    d.hdl64_return_mode =
        vd::parse_hdl64_return_mode(c.lidar.hdl64_return_mode).value_or(vd::Hdl64ReturnMode::Auto);
    return d;
  }
  static ScanAssemblerConfig assembler_config(const config::Config& c, vd::SensorModel model) {
    ScanAssemblerConfig a;
    a.cut_angle_deg = c.lidar.cut_angle_deg;
    a.max_points = scan_capacity(c, model);
    return a;
  }
  vd::PacketDecoder decoder_;
  ScanAssembler assembler_;
  Scan scan_;
  std::unique_ptr<DecodedPacket> packet_;  // 12 kB: on the heap, once
  std::int64_t current_arrival_ns_ = 0;
  std::int64_t scan_stamp_ns_ = 0;
  std::int64_t max_gap_ns_;
  std::int64_t last_taken_ns_ = 0;  ///< arrival of the last packet the assembler took
  std::uint64_t stale_revolutions_ = 0;
};

/// The scan matcher on a thread of its own, started once: it registers a scan while the
/// perception thread bins the same points and computes their features (both only read them),
/// so the egomotion adds to the scan's latency only what outlasts that. Posting and waiting are
/// one atomic word each (no lock, no allocation). With navigation inputs (the IMU and GPS
/// readers' rings, nav_readers.hpp) it also runs the EKF: before each registration it takes
/// the measurements stamped up to the scan, in time order, and with egomotion.guess ekf the
/// ICP starts from the EKF's motion since the previous scan where the EKF can tell it.
class EgomotionWorker {
 public:
  EgomotionWorker(const egomotion::ScanMatcherConfig& c, std::size_t max_points, std::vector<NavRing*> rings,
                  const egomotion::NavigatorConfig& nav, bool guess_from_ekf)
      : matcher_(c, max_points), rings_(std::move(rings)), guess_from_ekf_(guess_from_ekf) {
    if (!rings_.empty()) navigator_ = std::make_unique<egomotion::Navigator>(nav);
    thread_ = std::thread([this] { loop(); });
  }
  ~EgomotionWorker() {
    stop_.store(true, std::memory_order_relaxed);
    request_.value.fetch_add(1, std::memory_order_release);
    request_.notify();
    thread_.join();
  }
  EgomotionWorker(const EgomotionWorker&) = delete;
  EgomotionWorker& operator=(const EgomotionWorker&) = delete;

  /// Starts registering `points` (valid until wait() returns), stamped `stamp_ns`; `fresh`:
  /// forget the previous scan first (this one is a First). A job still running is finished
  /// first, so the worker never reads a scan that has been replaced.
  void post(std::span<const Point> points, bool fresh, std::int64_t stamp_ns) {
    (void)wait();
    points_ = points;
    fresh_ = fresh;
    stamp_ns_ = stamp_ns;
    fn_ = nullptr;
    request_.value.fetch_add(1, std::memory_order_release);
    request_.notify();
  }
  /// The registration of the last post() (at once when it is done already).
  const egomotion::MotionEstimate& wait() {
    const std::uint64_t want = request_.value.load(std::memory_order_relaxed);
    done_.wait_until([want](std::uint64_t v) { return v == want; });
    return matcher_.last();
  }
  /// The last registration; only after wait().
  [[nodiscard]] const egomotion::MotionEstimate& last() const { return matcher_.last(); }
  /// The EKF (null without navigation inputs); only after wait().
  [[nodiscard]] const egomotion::Navigator* navigator() const { return navigator_.get(); }
  /// fn(index) on the worker's thread (thread settings at start-up); returns when done.
  void on_thread(const std::function<void(int)>& fn, int index) {
    fn_ = &fn;
    index_ = index;
    request_.value.fetch_add(1, std::memory_order_release);
    request_.notify();
    (void)wait();
  }

 private:
  /// Feeds the EKF every measurement stamped up to `until`, oldest first across the rings;
  /// later ones stay for the next scan.
  void drain(std::int64_t until) {
    for (;;) {
      NavRing* from = nullptr;
      const egomotion::NavMeasurement* best = nullptr;
      for (NavRing* r : rings_) {
        const egomotion::NavMeasurement* f = r->front();
        if (f != nullptr && f->t_ns <= until && (best == nullptr || f->t_ns < best->t_ns)) {
          best = f;
          from = r;
        }
      }
      if (best == nullptr) return;
      (void)navigator_->feed(*best);  // what it refuses, the filter counts
      from->pop();
    }
  }
  void match() {
    if (fresh_) matcher_.reset();
    if (!navigator_) {
      (void)matcher_.match(points_);
      return;
    }
    drain(stamp_ns_);
    if (fresh_) navigator_->forget_scan();
    egomotion::Pose2d guess;
    const bool told = navigator_->motion_to_scan(stamp_ns_, guess);
    (void)matcher_.match(points_, told && guess_from_ekf_ ? &guess : nullptr);
  }
  void loop() {
    std::uint64_t seen = 0;
    for (;;) {
      request_.wait_until([seen](std::uint64_t v) { return v != seen; });
      seen = request_.value.load(std::memory_order_acquire);
      if (stop_.load(std::memory_order_relaxed)) return;
      if (fn_ != nullptr) {
        (*fn_)(index_);
        ::pthread_setname_np(::pthread_self(), "terraind-ego");  // its own name in ps / top
      } else {
        match();
      }
      done_.value.store(seen, std::memory_order_release);
      done_.notify();
    }
  }

  egomotion::ScanMatcher matcher_;
  std::vector<NavRing*> rings_;
  std::unique_ptr<egomotion::Navigator> navigator_;
  bool guess_from_ekf_ = false;
  std::span<const Point> points_;
  bool fresh_ = false;
  std::int64_t stamp_ns_ = 0;
  const std::function<void(int)>* fn_ = nullptr;
  int index_ = 0;
  std::atomic<bool> stop_{false};
  WaitWord<std::uint64_t> request_, done_;
  std::thread thread_;  // last: starts once everything above exists
};

static_assert(kNumEkfInputs == static_cast<int>(egomotion::EkfInput::kCount));
static_assert(kNumEkfOutcomes == static_cast<int>(egomotion::EkfStatus::Invalid) + 1);

/// Terrain classifier (pipeline/terrain): grid, features, MRF, per-point labels.
/// With egomotion.source icp, each scan is registered against the previous one (beside the
/// binning, EgomotionWorker) and the label memory moved by that motion before the MRF is
/// built; the classifier samples the remembered cells the scan does not see (thesis 4.5). A
/// motion that is lost forgets the memory.
class TerrainAdapter final : public TerrainStage {
 public:
  TerrainAdapter(const terrain::ClassifierConfig& k, const terrain::Model& m, const config::Config& c,
                 const std::vector<NavRing*>& nav_rings)
      : c_(k, m) {
    if (c.egomotion.source == "icp") {
      matcher_ = std::make_unique<EgomotionWorker>(setup::scan_matcher_config(c), k.max_points, nav_rings,
                                                   setup::navigator_config(c), c.egomotion.guess == "ekf");
      max_gap_ns_ = static_cast<std::int64_t>(c.egomotion.max_gap_s * 1e9);
      if (c.egomotion.carry_over) {
        memory_ = std::make_unique<egomotion::LabelMemory>(k.geometry, setup::label_memory_config(c));
        carry_weight_ = static_cast<float>(c.egomotion.carry_weight);
      }
      if (c.tracking.enabled) {
        objects_ = std::make_unique<tracking::ObjectExtractor>(k.geometry, setup::object_config(c), k.max_points);
        change_ = std::make_unique<tracking::ChangeMaps>(k.geometry);
        tracker_ = std::make_unique<tracking::Tracker>(setup::tracker_config(c));
        if (c.tracking.prior) prior_.assign(static_cast<std::size_t>(k.geometry.num_cells()), 0.0F);
        record_.assign(static_cast<std::size_t>(k.geometry.num_cells()), Terrain::Unknown);
      }
      before_problem_ = [this] {
        const egomotion::MotionEstimate& e = matcher_->wait();
        const bool ok = e.status == egomotion::MotionStatus::Ok;
        if (memory_) {
          if (ok) {
            memory_->advance(e.previous_from_current);
          } else {
            memory_->reset();
          }
          c_.set_carried(memory_->carried(), carry_weight_);
        }
        if (tracker_) {
          // thesis ch. 5-6: this scan's objects, tracked with this scan's motion; the trails
          // and predictions shape this scan's MRF
          const egomotion::Pose2d* motion = ok ? &e.previous_from_current : nullptr;
          const std::span<const tracking::Detection> d = objects_->extract(points_, c_);
          change_->update(*objects_, c_, motion);
          tracker_->update(d, stamp_ns_, motion, objects_.get(), change_.get());
          if (!prior_.empty()) {
            tracker_->trail_prior(c_.config().geometry, prior_);
            c_.set_trail_prior(prior_);
          }
        }
      };
    }
  }
  void classify(const ScanView& scan, LabelGrid& grid, std::uint8_t* point_labels) override {
    const std::span<const Point> points(scan.points, scan.count);
    if (matcher_) {
      // A gap in the scans (the sensor or the replay paused, the clock went back): what the
      // memory holds may no longer be where it was; start afresh instead of registering.
      const bool gap = have_stamp_ && (scan.stamp_ns < last_stamp_ns_ || scan.stamp_ns - last_stamp_ns_ > max_gap_ns_);
      last_stamp_ns_ = scan.stamp_ns;
      have_stamp_ = true;
      matcher_->post(points, gap, scan.stamp_ns);
      points_ = points;
      stamp_ns_ = scan.stamp_ns;
    }
    (void)c_.classify(points, std::span<std::uint8_t>(point_labels, scan.count),
                      matcher_ ? &before_problem_ : nullptr);
    if (memory_) {
      if (tracker_) {
        // a moving object's cells are not remembered: it will have left them
        std::copy(c_.grid().labels.begin(), c_.grid().labels.end(), record_.begin());
        tracker_->mask_moving(c_.config().geometry, record_);
        memory_->record(record_, c_.problem().state);
      } else {
        memory_->record(c_.grid().labels, c_.problem().state);
      }
    }
    // Same geometry, same size: a copy, no allocation.
    std::copy(c_.grid().labels.begin(), c_.grid().labels.end(), grid.labels.begin());
  }
  [[nodiscard]] GridGeometry geometry() const override { return c_.config().geometry; }
  [[nodiscard]] TerrainScanCounts last_counts() const override {
    const terrain::ScanStats& s = c_.stats();
    TerrainScanCounts t{s.self_filtered, s.dropped, s.intensity_out_of_model_range, s.mean_intensity,
                        s.intensity_features_dropped};
    t.disputed_cells = s.disputed_cells;
    t.sampler_threads = s.sampler_threads;
    if (s.sampler_path_chosen) t.pool_choice = c_.pool_choice();
    t.intensity_rescale = s.intensity_rescale;
    t.intensity_rescale_scans = s.intensity_rescale_scans;
    t.bad_intensity = s.bad_intensity;
    t.beyond_range = s.beyond_range;
    if (matcher_) {
      t.egomotion = matcher_->last().status;
      t.ekf_guess = matcher_->last().external_guess;
      t.egomotion_unconstrained = matcher_->last().unconstrained && t.egomotion == egomotion::MotionStatus::Ok;
      if (const egomotion::Navigator* n = matcher_->navigator()) {
        t.has_ekf = true;
        for (std::size_t k = 0; k < t.ekf_inputs.size(); ++k) {
          const egomotion::EkfInputCounts& e = n->ekf().counts(static_cast<egomotion::EkfInput>(k));
          for (std::size_t o = 0; o < t.ekf_inputs[k].size(); ++o) {
            t.ekf_inputs[k][o] = e.of(static_cast<egomotion::EkfStatus>(o));
          }
        }
      }
    }
    if (memory_) t.carried_cells = memory_->carried_cells();
    if (tracker_) t.tracking = tracker_->stats();
    return t;
  }
  [[nodiscard]] const tracking::Tracker* tracker() const override { return tracker_.get(); }
  void on_worker_threads(const std::function<void(int)>& fn) override {
    c_.on_sampler_threads(fn);
    if (matcher_) matcher_->on_thread(fn, c_.config().threads + 1);  // after the sampler's
  }

 private:
  terrain::TerrainClassifier c_;
  std::unique_ptr<EgomotionWorker> matcher_;
  std::function<void()> before_problem_;  // built once: calling it allocates nothing
  std::int64_t max_gap_ns_ = 0, last_stamp_ns_ = 0;
  bool have_stamp_ = false;
  std::unique_ptr<egomotion::LabelMemory> memory_;
  float carry_weight_ = 0.0F;
  // tracking.enabled (thesis ch. 5-6)
  std::unique_ptr<tracking::ObjectExtractor> objects_;
  std::unique_ptr<tracking::ChangeMaps> change_;
  std::unique_ptr<tracking::Tracker> tracker_;
  std::vector<float> prior_;  // eq. 6.7 per cell (empty: tracking.prior false)
  std::vector<Terrain> record_;  // the labels the memory records, moving objects taken out
  std::span<const Point> points_;
  std::int64_t stamp_ns_ = 0;
};

/// Spline-template planner (pipeline/planner, thesis 4.7).
class PlannerAdapter final : public PlannerStage {
 public:
  PlannerAdapter(const planner::PlannerParams& p, const GridGeometry& g, const planner::Goal& goal,
                 double inject_delay_ms)
      : planner_(p, g), goal_(goal), result_(std::make_unique<planner::PlanResult>()),
        inject_delay_(std::chrono::microseconds(static_cast<std::int64_t>(inject_delay_ms * 1e3))) {}
  void plan(const LabelGrid& grid, const ScanView& /*scan*/, const tracking::Tracker* tracker,
            PlanResult& out) override {
    planner::PlanRequest req;
    req.goal = goal_;
    req.last_steering_deg = last_steering_deg_;
    req.current_band = band_;
    int extra = 0;
    req.moving = moving_objects(tracker, extra);
    const auto t0 = std::chrono::steady_clock::now();
    planner_.plan(grid, req, *result_);
    if (inject_delay_.count() > 0) {
      // Fault injection (planner.inject_delay_ms): run late like an overrunning planner.
      while (std::chrono::steady_clock::now() < t0 + inject_delay_) {
      }
    }
    const planner::PlanResult& r = *result_;
    out.ok = r.ok;
    out.mode = r.mode;
    out.speed_mps = static_cast<float>(r.speed_mps);
    out.steering_deg = static_cast<float>(r.steering_deg);
    out.template_index = r.template_index;
    out.admissible = r.admissible;
    out.moving_objects = r.moving_used;
    out.moving_ignored = r.moving_ignored + extra;
    out.moving_refused = r.moving_refused;
    out.unseen_refused = r.unseen_refused;
    if (r.ok) {
      last_steering_deg_ = r.steering_deg;
      band_ = r.band;
    } else {
      band_ = 0;  // from a stop, start again in the slowest band
    }
  }

 private:
  /// The tracker's moving tracks in the planner's terms: the scan's levelled frame (the
  /// grid's), the filter's position and velocity with their largest standard deviations, the
  /// class's acceleration noise. `extra`: moving tracks beyond the table.
  std::span<const planner::MovingObstacle> moving_objects(const tracking::Tracker* tracker, int& extra) {
    extra = 0;
    if (tracker == nullptr || !planner_.params().moving.enabled) return {};
    const tracking::TrackerConfig& tc = tracker->config();
    std::size_t n = 0;
    for (const tracking::Track& t : tracker->tracks()) {
      if (!t.moving) continue;
      if (n == moving_.size()) {
        ++extra;
        continue;
      }
      const bool ped = t.cls == tracking::ObjectClass::Pedestrian;
      const egomotion::Pose2d pose = tracker->current_pose(t);
      const Eigen::Vector2d v = tracker->current_velocity(t);
      planner::MovingObstacle& o = moving_[n++];
      o.x_m = pose.x_m;
      o.y_m = pose.y_m;
      o.vx_mps = v.x();
      o.vy_mps = v.y();
      o.yaw_rad = pose.yaw_rad;
      o.cylinder = ped;
      o.length_m = t.length_m;
      o.width_m = ped ? t.length_m : t.width_m;
      o.position_sigma_m = std::sqrt(largest_eigenvalue(t.P(0, 0), t.P(0, 1), t.P(1, 1)));
      o.velocity_sigma_mps = std::sqrt(largest_eigenvalue(t.P(2, 2), t.P(2, 3), t.P(3, 3)));
      // A pedestrian may turn or stop at any time: its class's acceleration noise. A vehicle
      // keeps to its heading over a few seconds, and the filter's velocity covers the rest
      // (the tracker's vehicle process noise, 3 m/s^2, would grow it by 6 m in 2 s).
      o.accel_sigma_mps2 = ped ? tc.pedestrian_accel_sigma_mps2 : 0.0;
    }
    return {moving_.data(), n};
  }
  /// Of the symmetric 2x2 matrix [a b; b d].
  static double largest_eigenvalue(double a, double b, double d) {
    return std::max(0.0, 0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b));
  }

  planner::Planner planner_;
  std::array<planner::MovingObstacle, planner::kMaxMovingObstacles> moving_{};
  planner::Goal goal_;
  std::unique_ptr<planner::PlanResult> result_;  // holds a 4 kB path: on the heap, once
  std::chrono::microseconds inject_delay_;
  double last_steering_deg_ = 0.0;
  int band_ = 0;
};

/// Safety monitor + frame shaping (pipeline/vehicle) onto the bus and GPIO (hal): the vehicle
/// area's VehicleLink does one command period per call.
class VehicleCommand final : public CommandStage {
 public:
  VehicleCommand(std::unique_ptr<hal::CanBus> bus, std::unique_ptr<hal::VehicleGpio> gpio,
                 const vehicle::ControllerParams& cp, const config::CanConfig& can,
                 double period_ms, bool has_pulse_line)
      : bus_(std::move(bus)),
        gpio_(std::move(gpio)),
        controller_(cp),
        link_(*bus_, gpio_.get(), controller_, can.drive_command_id, can.status_id),
        period_ns_(static_cast<std::int64_t>(period_ms * 1e6)),
        has_pulse_line_(has_pulse_line && gpio_ != nullptr) {}

  int send(const CommandInput& in, std::uint8_t* payload) override {
    const PlanResult& p = *in.plan;
    controller_.on_scan(in.scan_arrival_ns);
    vehicle::PlanCommand pc;
    pc.ok = p.ok && p.mode == vehicle::DriveMode::Drive;
    pc.speed_mps = p.speed_mps;
    pc.steering_deg = p.steering_deg;
    pc.template_index = p.template_index;
    pc.plan_time_ms = in.plan_time_ms;
    controller_.on_plan(in.now_ns, pc, in.deadline_missed);
    return tick(in.now_ns, in.stamp_ns, payload);
  }
  void scan_dropped() override { controller_.on_scan_dropped(); }
  [[nodiscard]] std::int64_t next_timeout_ns() const override { return controller_.safety().next_timeout_ns(); }
  [[nodiscard]] const hal::CanBusStats& bus_stats() const override { return link_.bus_stats(); }
  int idle(std::int64_t now_ns, std::int64_t stamp_ns) override {
    std::uint8_t scratch[vehicle::kFrameBytes];
    return tick(now_ns, stamp_ns, scratch);
  }
  int shutdown(std::int64_t now_ns, std::int64_t stamp_ns) override {
    const std::uint64_t before = link_.stats().drive_frames;
    link_.shutdown(now_ns, stamp_ns);
    return link_.stats().drive_frames > before ? static_cast<int>(vehicle::kFrameBytes) : -1;
  }
  [[nodiscard]] bool speed_pulses(std::uint64_t& edges, std::int64_t& polled_ns) const override {
    return has_pulse_line_ && link_.speed_pulses(edges, polled_ns);
  }
  [[nodiscard]] bool pulse_faults(std::uint64_t& queue_full, std::uint64_t& read_errors) const override {
    const hal::GpioStats* g = link_.gpio_stats();
    if (!has_pulse_line_ || g == nullptr) return false;
    queue_full = g->pulse_queue_full;
    read_errors = g->pulse_read_errors;
    return true;
  }
  [[nodiscard]] std::int64_t period_ns() const override { return period_ns_; }

 private:
  int tick(std::int64_t now_ns, std::int64_t stamp_ns, std::uint8_t* payload) {
    const std::uint64_t before = link_.stats().drive_frames;
    const vehicle::ControllerOutput& out = link_.tick(now_ns, stamp_ns);
    std::copy(out.drive_bytes.begin(), out.drive_bytes.end(), payload);
    return link_.stats().drive_frames > before ? static_cast<int>(vehicle::kFrameBytes) : -1;
  }
  std::unique_ptr<hal::CanBus> bus_;
  std::unique_ptr<hal::VehicleGpio> gpio_;
  vehicle::VehicleController controller_;
  hal::VehicleLink link_;
  std::int64_t period_ns_;
  bool has_pulse_line_;
};

planner::PlannerParams planner_params(const config::PlannerConfig& p) {
  planner::PlannerParams k;
  k.templates.robot.wheelbase_m = p.wheelbase_m;
  k.templates.robot.width_m = p.width_m;
  k.templates.robot.length_m = p.length_m;
  k.templates.robot.max_steering_deg = p.max_steering_deg;
  k.templates.robot.safety_distance_m = p.safety_distance_m;
  k.templates.bands = {{{p.slow_speed_mps, p.slow_length_m},
                        {p.medium_speed_mps, p.medium_length_m},
                        {p.fast_speed_mps, p.fast_length_m}}};
  k.templates.templates_per_band = p.templates_per_band;
  k.templates.max_lateral_accel_mps2 = p.max_lateral_accel_mps2;
  k.templates.heading_bins = p.heading_bins;
  k.cost_street = p.cost_street;
  k.cost_rough = p.cost_rough;
  k.cost_unknown = p.cost_unknown;
  k.max_unknown_share = p.max_unknown_share;
  k.smoothness_per_deg = p.smoothness_per_deg;
  k.band_penalty = p.band_penalty;
  k.chain_candidates = p.chain_candidates;
  k.moving.enabled = p.avoid_moving;
  k.moving.horizon_s = p.moving_horizon_s;
  k.moving.time_margin_s = p.moving_time_margin_s;
  k.moving.sigmas = p.moving_sigmas;
  k.moving.clearance_m = p.moving_clearance_m;
  k.moving.clearance_cost = p.moving_clearance_cost;
  return k;
}

/// The Velodyne model: lidar.sensor, else what the capture showed, else the calibration's laser
/// count; Unknown when none of them tells.
vd::SensorModel pick_model(const config::Config& c, const StageOptions& opt,
                           std::size_t calibration_lasers) {
  if (c.lidar.sensor != "auto") return *vd::parse_sensor_model(c.lidar.sensor);
  if (opt.detected_model != vd::SensorModel::Unknown) return opt.detected_model;
  switch (calibration_lasers) {
    case 64: return vd::SensorModel::Hdl64e;
    case 32: return vd::SensorModel::Hdl32e;
    case 16: return vd::SensorModel::Vlp16;
    default: return vd::SensorModel::Unknown;
  }
}

}  // namespace

Stages make_stages(const config::Config& c, const StageOptions& opt) {
  Stages s;
  // decode + assemble
  const bool calibrated = !c.lidar.calibration.empty();
  std::size_t calibration_lasers = 0;
  if (calibrated) calibration_lasers = vd::real_laser_count(vd::load_calibration(c.lidar.calibration));
  const vd::SensorModel model = pick_model(c, opt, calibration_lasers);
  if (model == vd::SensorModel::Unknown) {
    // Scans that arrive as points (an Ouster's, any lidar's in KITTI layout) need no decoder.
    if (!opt.points_input || calibrated) {
      throw std::runtime_error(
          "lidar.sensor is 'auto' and neither the calibration (" + std::to_string(calibration_lasers) +
          " lasers) nor the packets tell the sensor: set lidar.sensor to hdl64e, hdl32e or vlp16");
    }
    s.absent.emplace_back("decode, assemble (the scans arrive as points; lidar.sensor auto names no Velodyne)");
  } else {
    const vd::Calibration cal =
        calibrated ? vd::load_calibration(c.lidar.calibration, model) : vd::default_calibration(model);
    s.front_end = std::make_unique<VelodyneFrontEnd>(model, cal, c);
    s.present.push_back("decode (Velodyne " + std::string(vd::to_string(model)) + ", " +
                        (calibrated ? c.lidar.calibration.filename().string() : std::string("factory angles")) +
                        ")");
    s.present.emplace_back("assemble (revolutions cut at " + std::to_string(c.lidar.cut_angle_deg) +
                           " deg, up to " + std::to_string(scan_capacity(c, model)) + " points)");
  }
  // classify
  if (c.model.path.empty()) {
    s.absent.emplace_back("classify (model.path not set: no trained feature model)");
  } else {
    terrain::ClassifierConfig k = setup::classifier_config(c);
    k.seed = opt.seed;
    const terrain::Model m = config::load_model_file(c.model.path);
    s.terrain = std::make_unique<TerrainAdapter>(k, m, c, opt.nav_rings);
    s.present.push_back("classify (model " + c.model.path.filename().string() +
                        (c.egomotion.source == "icp"
                             ? std::string(c.egomotion.carry_over ? ", egomotion icp, carry-over" : ", egomotion icp") +
                                   (c.tracking.enabled ? (c.tracking.prior ? ", tracking with trail prior" : ", tracking")
                                                       : "")
                             : std::string()) +
                        ")");
  }
  // plan (needs a grid to plan on)
  if (s.terrain) {
    planner::Goal goal;
    std::string err;
    if (!planner::parse_goal(c.planner.goal, goal, err)) {
      throw std::runtime_error("planner.goal: " + err);
    }
    s.planner = std::make_unique<PlannerAdapter>(planner_params(c.planner), s.terrain->geometry(), goal,
                                                 c.planner.inject_delay_ms);
    s.present.push_back("plan (spline templates, goal " + c.planner.goal + ")");
  } else {
    s.absent.emplace_back("plan (no classified grid to plan on: every command is Stop)");
  }
  // command: safety monitor + DriveCommand / Status frames on the bus, GPIO lines
  {
    hal::CanBusOptions o;
    o.backend = opt.replay ? "log" : c.can.backend;
    o.interface = c.can.interface;
    o.log_path = opt.replay ? opt.command_log : c.can.log_path;
    o.socket_address = c.can.socket_address;
    auto bus = hal::open_can_bus(o);
    const std::string name = bus->name();
    std::unique_ptr<hal::VehicleGpio> gpio;
    if (!opt.replay && c.gpio.backend != "none") {
      hal::GpioOptions g;
      g.backend = c.gpio.backend;
      g.chip = c.gpio.chip;
      g.estop_line = c.gpio.estop_line;
      g.system_ok_line = c.gpio.system_ok_line;
      g.speed_pulse_line = c.gpio.speed_pulse_line;
      g.file_dir = c.gpio.file_dir;
      g.estop_active_low = c.gpio.estop_active_low;
      g.system_ok_active_low = c.gpio.system_ok_active_low;
      gpio = hal::open_gpio(g);
    }
    vehicle::ControllerParams cp;
    cp.safety.lidar_timeout_s = c.safety.lidar_timeout_s;
    cp.safety.plan_timeout_s = c.safety.plan_timeout_s;
    cp.safety.max_consecutive_misses = c.safety.max_consecutive_misses;
    cp.safety.resume_after_s = c.safety.resume_after_s;
    // E2E data ids: the frame's CAN id unless configured (DESIGN.md "CAN").
    cp.drive_data_id = static_cast<std::uint16_t>(
        c.can.drive_command_data_id >= 0 ? static_cast<std::uint32_t>(c.can.drive_command_data_id)
                                         : c.can.drive_command_id);
    cp.status_data_id = static_cast<std::uint16_t>(
        c.can.status_data_id >= 0 ? static_cast<std::uint32_t>(c.can.status_data_id)
                                  : c.can.status_id);
    char ids[64];
    std::snprintf(ids, sizeof ids, "DriveCommand 0x%X + Status 0x%X", c.can.drive_command_id,
                  c.can.status_id);
    // Command period between scans: can.period_ms, 0 = the scan period (60 / lidar.rpm s).
    const double period_ms = c.can.period_ms > 0.0 ? c.can.period_ms : 60000.0 / c.lidar.rpm;
    s.command =
        std::make_unique<VehicleCommand>(std::move(bus), std::move(gpio), cp, c.can, period_ms,
                                         !c.gpio.speed_pulse_line.empty());
    s.present.push_back(std::string("command (safety monitor, ") + ids + " on " + name +
                        (c.gpio.backend != "none" && !opt.replay ? ", GPIO " + c.gpio.backend : "") +
                        ")");
  }
  return s;
}

}  // namespace terraind::daemon
