#include "terraind/pipeline/tracking/tracker.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

namespace terraind::tracking {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("tracking.tracker: " + what);
}
bool positive(double v) { return std::isfinite(v) && v > 0.0; }

struct Point2 {
  double x, y;
};
Point2 apply(const egomotion::Pose2d& p, double x, double y) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  return {p.x_m + c * x - s * y, p.y_m + s * x + c * y};
}
double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

/// The covariance of a detection's position against the track's predicted one.
Eigen::Matrix2d innovation_covariance(const Track& t, double r2) {
  Eigen::Matrix2d S = t.P.topLeftCorner<2, 2>();
  S(0, 0) += r2;
  S(1, 1) += r2;
  return S;
}

/// A track now, as a trail entry: its position, heading (its box's orientation until it has
/// one) and largest box.
TrailEntry entry_of(const Track& t) {
  TrailEntry e;
  e.x_m = t.x(0);
  e.y_m = t.x(1);
  e.yaw_rad = t.heading_known ? t.heading : t.box_yaw;
  e.speed_mps = static_cast<float>(t.speed());
  e.length_m = t.length_m;
  e.width_m = t.width_m;
  return e;
}

/// Whether a vehicle box `e` adds (almost) no cell to `drawn`: less than half a length from it
/// along the same heading, the two overlap by more than half.
bool adds_nothing(const TrailEntry& drawn, const TrailEntry& e) {
  return std::hypot(e.x_m - drawn.x_m, e.y_m - drawn.y_m) < 0.5 * e.length_m &&
         std::abs(std::remainder(e.yaw_rad - drawn.yaw_rad, 2.0 * std::numbers::pi)) < 0.1;
}

/// fn(cell) for the cells of `geometry` an entry (odometry frame) covers.
template <class Fn>
void cover(const GridGeometry& geometry, const egomotion::Pose2d& current_from_odometry, ObjectClass cls,
           const TrailEntry& e, Fn&& fn) {
  const Point2 p = apply(current_from_odometry, e.x_m, e.y_m);
  for_each_covered_cell(geometry, cls, p.x, p.y, e.yaw_rad + current_from_odometry.yaw_rad, e.length_m, e.width_m,
                        std::forward<Fn>(fn));
}
}  // namespace

Tracker::Tracker(const TrackerConfig& config) : config_(config) {
  require(config.max_tracks >= 1 && config.max_tracks <= 4096, "max_tracks must be 1..4096");
  require(config.max_misses >= 0, "max_misses must be >= 0");
  require(positive(config.max_gap_s), "max_gap_s must be > 0");
  require(positive(config.gate_chi2), "gate_chi2 must be > 0");
  require(positive(config.measurement_sigma_m), "measurement_sigma_m must be > 0");
  require(positive(config.vehicle_accel_sigma_mps2) && positive(config.pedestrian_accel_sigma_mps2),
          "the accel sigmas must be > 0");
  require(positive(config.initial_speed_sigma_mps), "initial_speed_sigma_mps must be > 0");
  require(config.min_hits >= 2, "min_hits must be >= 2 (a speed needs two detections)");
  require(config.vehicle_min_speed_mps >= 0.0 && config.pedestrian_min_speed_mps >= 0.0 &&
              config.min_speed_chi2 >= 0.0 && config.vehicle_min_travel_m >= 0.0 &&
              config.pedestrian_min_travel_m >= 0.0,
          "the minimum speeds, travels and min_speed_chi2 must be >= 0");
  require(config.min_evidence_cells >= 0, "min_evidence_cells must be >= 0");
  require(std::isfinite(config.max_heading_offset_deg) && config.max_heading_offset_deg >= 0.0 &&
              config.max_heading_offset_deg <= 90.0,
          "max_heading_offset_deg must be 0..90");
  require(std::isfinite(config.min_evidence_per_scan) && config.min_evidence_per_scan >= 0.0,
          "min_evidence_per_scan must be >= 0");
  require(config.trail_capacity >= 2, "trail_capacity must be >= 2");
  require(positive(config.trail_spacing_m), "trail_spacing_m must be > 0");
  require(config.max_lost_trails >= 0, "max_lost_trails must be >= 0");
  require(positive(config.trail_max_age_s), "trail_max_age_s must be > 0");
  require(std::isfinite(config.max_prediction_s) && config.max_prediction_s >= 0.0,
          "max_prediction_s must be >= 0");
  require(positive(config.prediction_step_s), "prediction_step_s must be > 0");
  require(std::isfinite(config.max_turn_rate_rps) && config.max_turn_rate_rps >= 0.0,
          "max_turn_rate_rps must be >= 0");
  steps_ = static_cast<int>(std::floor(config.max_prediction_s / config.prediction_step_s + 1e-9));
  require(steps_ <= 1000, "max_prediction_s / prediction_step_s must be at most 1000 steps");
  tracks_.resize(static_cast<std::size_t>(config.max_tracks));
  trails_.resize(static_cast<std::size_t>(config.max_tracks + config.max_lost_trails));
  for (Trail& t : trails_) t.entries.resize(static_cast<std::size_t>(config.trail_capacity));
  require(config.max_detections >= 1 && config.max_detections <= 4096, "max_detections must be 1..4096");
  track_used_.assign(static_cast<std::size_t>(config.max_tracks), 0);
  det_used_.assign(static_cast<std::size_t>(config.max_detections), 0);
  pairs_.reserve(static_cast<std::size_t>(config.max_tracks) * static_cast<std::size_t>(config.max_detections));
  prediction_.resize(static_cast<std::size_t>(std::max(steps_, 1)));
}

void Tracker::reset() {
  active_ = 0;
  for (Trail& t : trails_) {
    t.in_use = false;
    t.count = 0;
  }
  odometry_ = {};
  started_ = false;
  ++stats_.resets;
  stats_.active = stats_.moving = stats_.lost_trails = 0;
}

int Tracker::take_trail_slot(std::int64_t now_ns) {
  int oldest = -1;
  for (std::size_t i = 0; i < trails_.size(); ++i) {
    Trail& t = trails_[i];
    if (t.in_use && !t.alive &&
        static_cast<double>(now_ns - t.last_ns) * 1e-9 > config_.trail_max_age_s) {
      t.in_use = false;  // aged out
    }
    if (!t.in_use) return static_cast<int>(i);
    if (!t.alive && (oldest < 0 || t.last_ns < trails_[static_cast<std::size_t>(oldest)].last_ns)) {
      oldest = static_cast<int>(i);
    }
  }
  return oldest;  // the oldest lost trail gives its slot (-1: all held by tracks)
}

void Tracker::append_trail(Track& t, std::int64_t now_ns) {
  Trail& tr = trails_[static_cast<std::size_t>(t.trail)];
  const TrailEntry e = entry_of(t);
  tr.cls = t.cls;
  tr.moving = t.moving;
  tr.last_ns = now_ns;
  if (tr.count > 0) {
    TrailEntry& last = tr.entries[static_cast<std::size_t>(tr.count - 1)];
    if (std::hypot(e.x_m - last.x_m, e.y_m - last.y_m) < config_.trail_spacing_m) {
      // not far enough for a new entry: keep the newest size, which only grows
      last.length_m = e.length_m;
      last.width_m = e.width_m;
      return;
    }
  }
  if (tr.count == config_.trail_capacity) {
    // full: drop every other entry of the older half (entries 1 .. half-1), keeping the whole
    // trail's extent (entry 0); that half holds entry 1 at least, so a trail of 2 or 3 entries
    // loses its second oldest and a slot is always freed
    int w = 1;
    const int half = std::max(tr.count / 2, 2);
    for (int r = 2; r < half; r += 2) tr.entries[static_cast<std::size_t>(w++)] = tr.entries[static_cast<std::size_t>(r)];
    for (int r = half; r < tr.count; ++r) tr.entries[static_cast<std::size_t>(w++)] = tr.entries[static_cast<std::size_t>(r)];
    tr.count = w;
  }
  tr.entries[static_cast<std::size_t>(tr.count++)] = e;
}

void Tracker::release_track(int index, std::int64_t now_ns) {
  Track& t = tracks_[static_cast<std::size_t>(index)];
  Trail& tr = trails_[static_cast<std::size_t>(t.trail)];
  tr.alive = false;
  tr.last_ns = now_ns;
  // only a moving object's trail says where traffic goes
  if (!t.moving || config_.max_lost_trails == 0) tr.in_use = false;
  if (t.moving) ++stats_.tracks_lost;
  tracks_[static_cast<std::size_t>(index)] = tracks_[static_cast<std::size_t>(active_ - 1)];
  --active_;
}

void Tracker::update(std::span<const Detection> detections, std::int64_t stamp_ns,
                     const egomotion::Pose2d* previous_from_current, const ObjectExtractor* objects,
                     const ChangeMaps* change) {
  const bool evidence = objects != nullptr && change != nullptr;
  double dt = static_cast<double>(stamp_ns - last_ns_) * 1e-9;
  const bool motion_ok = previous_from_current != nullptr && std::isfinite(previous_from_current->x_m) &&
                         std::isfinite(previous_from_current->y_m) && std::isfinite(previous_from_current->yaw_rad);
  if (started_ && (!motion_ok || !(dt > 0.0) || dt > config_.max_gap_s)) reset();
  if (!started_) {
    started_ = true;
    odometry_ = {};
    dt = 0.0;
  } else {
    odometry_ = egomotion::compose(odometry_, *previous_from_current);
  }
  last_ns_ = stamp_ns;
  stats_.detections += detections.size();
  if (detections.size() > static_cast<std::size_t>(config_.max_detections)) {
    stats_.detections_ignored += detections.size() - static_cast<std::size_t>(config_.max_detections);
    detections = detections.first(static_cast<std::size_t>(config_.max_detections));
  }

  // predict
  for (int i = 0; i < active_; ++i) {
    Track& t = tracks_[static_cast<std::size_t>(i)];
    if (dt <= 0.0) continue;
    Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
    F(0, 2) = F(1, 3) = dt;
    const double q = t.cls == ObjectClass::Pedestrian ? config_.pedestrian_accel_sigma_mps2
                                                      : config_.vehicle_accel_sigma_mps2;
    const double q2 = q * q, dt2 = dt * dt;
    Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
    Q(0, 0) = Q(1, 1) = q2 * dt2 * dt2 / 4.0;
    Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = q2 * dt2 * dt / 2.0;
    Q(2, 2) = Q(3, 3) = q2 * dt2;
    t.x = F * t.x;
    t.P = (F * t.P * F.transpose() + Q).eval();
  }

  // gate and associate: global nearest neighbour, greedy over the pairs by distance
  const auto nd = detections.size();
  std::fill(det_used_.begin(), det_used_.begin() + static_cast<std::ptrdiff_t>(nd), std::uint8_t{0});
  std::fill(track_used_.begin(), track_used_.end(), std::uint8_t{0});
  pairs_.clear();
  const double r2 = config_.measurement_sigma_m * config_.measurement_sigma_m;
  for (std::size_t j = 0; j < nd; ++j) {
    // a detection that is not a finite box of sensible size is not used (counted)
    const Detection& d = detections[j];
    const bool ok = std::isfinite(d.x_m) && std::isfinite(d.y_m) && std::isfinite(d.yaw_rad) &&
                    std::isfinite(d.length_m) && std::isfinite(d.width_m) && std::abs(d.x_m) < 1e4F &&
                    std::abs(d.y_m) < 1e4F && d.length_m >= 0.0F && d.width_m >= 0.0F && d.length_m < 100.0F &&
                    d.width_m < 100.0F;
    if (!ok || (d.cls != ObjectClass::Vehicle && d.cls != ObjectClass::Pedestrian)) {
      det_used_[j] = 1;  // neither associated nor a new track
      if (!ok) ++stats_.detections_ignored;
    }
  }
  for (int i = 0; i < active_; ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    const Eigen::Matrix2d Si = innovation_covariance(t, r2).inverse();
    for (std::size_t j = 0; j < nd; ++j) {
      if (det_used_[j] != 0) continue;
      const Point2 z = apply(odometry_, detections[j].x_m, detections[j].y_m);
      const Eigen::Vector2d y(z.x - t.x(0), z.y - t.x(1));
      const double d2 = y.dot(Si * y);
      if (d2 <= config_.gate_chi2) pairs_.push_back({d2, i, static_cast<int>(j)});  // reserved
    }
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const Pair& a, const Pair& b) {
    return a.d2 < b.d2 || (a.d2 == b.d2 && (a.track < b.track || (a.track == b.track && a.det < b.det)));
  });
  for (const Pair& p : pairs_) {
    if (track_used_[static_cast<std::size_t>(p.track)] != 0 || det_used_[static_cast<std::size_t>(p.det)] != 0) continue;
    track_used_[static_cast<std::size_t>(p.track)] = 1;
    det_used_[static_cast<std::size_t>(p.det)] = 1;
    ++stats_.associated;
    Track& t = tracks_[static_cast<std::size_t>(p.track)];
    const Detection& d = detections[static_cast<std::size_t>(p.det)];
    const Point2 z = apply(odometry_, d.x_m, d.y_m);
    const Eigen::Matrix<double, 4, 2> K = t.P.leftCols<2>() * innovation_covariance(t, r2).inverse();
    const Eigen::Vector2d y(z.x - t.x(0), z.y - t.x(1));
    t.x += K * y;
    Eigen::Matrix4d IKH = Eigen::Matrix4d::Identity();
    IKH.leftCols<2>() -= K;
    // Joseph form (R = r2 I), symmetrised through a temporary (Eigen aliases P = 0.5 (P + P^T))
    t.P = (IKH * t.P * IKH.transpose() + (r2 * K) * K.transpose()).eval();
    t.P = (0.5 * (t.P + t.P.transpose())).eval();
    if (evidence) {
      // the previous box, moved into this scan's frame
      const egomotion::Pose2d to_cur = current_from_odometry();
      const Point2 b = apply(to_cur, t.box_x, t.box_y);
      t.evidence += change->newly_occupied(*objects, d) +
                    change->vacated(b.x, b.y, t.box_yaw + to_cur.yaw_rad, t.length_m, t.width_m);
    }
    ++t.hits;
    t.misses = 0;
    ++t.votes[static_cast<std::size_t>(d.cls)];
    t.cls = t.votes[1] >= t.votes[2] ? ObjectClass::Vehicle : ObjectClass::Pedestrian;
    t.length_m = std::max(t.length_m, d.length_m);
    t.width_m = std::max(t.width_m, d.width_m);
    t.box_yaw = static_cast<float>(wrap(d.yaw_rad + odometry_.yaw_rad));
    t.box_x = z.x;
    t.box_y = z.y;
    const double v = t.speed();
    if (v > 0.5) {
      const double h = std::atan2(t.x(3), t.x(2));
      // the heading was last set at the track's last association above 0.5 m/s, which may be
      // several scans back (missed detections, a slow spell): the turn spans that time, not
      // one scan's. Beyond half a turn at the largest rate the wrapped difference is ambiguous.
      const double since_s = 1e-9 * static_cast<double>(stamp_ns - t.heading_ns);
      if (t.heading_known && since_s > 0.0 &&
          since_s * config_.max_turn_rate_rps < std::numbers::pi) {
        const double rate = std::clamp(wrap(h - t.heading) / since_s, -config_.max_turn_rate_rps,
                                       config_.max_turn_rate_rps);
        t.turn_rate = 0.7 * t.turn_rate + 0.3 * rate;
      }
      t.heading = h;
      t.heading_ns = stamp_ns;
      t.heading_known = true;
    }
    if (!t.moving && t.hits >= config_.min_hits) {
      const bool ped = t.cls == ObjectClass::Pedestrian;
      const double vmin = ped ? config_.pedestrian_min_speed_mps : config_.vehicle_min_speed_mps;
      const double travel_min = ped ? config_.pedestrian_min_travel_m : config_.vehicle_min_travel_m;
      const Eigen::Vector2d vel = t.x.tail<2>();
      const double chi2 = vel.dot(t.P.bottomRightCorner<2, 2>().inverse() * vel);
      const double travel = std::hypot(t.x(0) - t.birth_x, t.x(1) - t.birth_y);
      // a vehicle drives along its length: a clearly elongated box moving across it is clutter
      // whose outline wanders (a car seen from behind shows a short box: no test then)
      const bool elongated = !ped && d.length_m >= 2.5F && d.length_m >= 1.5F * d.width_m;
      const double offset = std::abs(std::remainder(std::atan2(t.x(3), t.x(2)) - t.box_yaw, std::numbers::pi));
      const bool along = !elongated || offset <= config_.max_heading_offset_deg * std::numbers::pi / 180.0;
      if (v >= vmin && chi2 >= config_.min_speed_chi2 && travel >= travel_min && along &&
          (!evidence || (t.evidence >= config_.min_evidence_cells &&
                         t.evidence >= config_.min_evidence_per_scan * (t.hits - 1)))) {
        t.moving = true;
        ++stats_.tracks_confirmed;
      }
    }
    append_trail(t, stamp_ns);
  }

  // unseen tracks age out (iterate down: release moves the last track into the gap)
  for (int i = active_ - 1; i >= 0; --i) {
    if (track_used_[static_cast<std::size_t>(i)] != 0) continue;
    Track& t = tracks_[static_cast<std::size_t>(i)];
    if (dt > 0.0 && ++t.misses > config_.max_misses) release_track(i, stamp_ns);
  }

  // new tracks from the unassociated detections
  const double v2 = config_.initial_speed_sigma_mps * config_.initial_speed_sigma_mps;
  for (std::size_t j = 0; j < nd; ++j) {
    if (det_used_[j] != 0) continue;
    const Detection& d = detections[j];  // a vehicle or a pedestrian (others are marked used)
    if (active_ >= config_.max_tracks) {
      ++stats_.tracks_refused;
      continue;
    }
    const int slot = take_trail_slot(stamp_ns);
    if (slot < 0) {
      ++stats_.tracks_refused;
      continue;
    }
    Track& t = tracks_[static_cast<std::size_t>(active_++)];
    t = Track{};
    t.id = next_id_++;
    const Point2 z = apply(odometry_, d.x_m, d.y_m);
    t.x << z.x, z.y, 0.0, 0.0;
    t.P = Eigen::Matrix4d::Zero();
    t.P(0, 0) = t.P(1, 1) = r2;
    t.P(2, 2) = t.P(3, 3) = v2;
    t.hits = 1;
    t.votes[static_cast<std::size_t>(d.cls)] = 1;
    t.cls = d.cls;
    t.birth_x = z.x;
    t.birth_y = z.y;
    t.length_m = d.length_m;
    t.width_m = d.width_m;
    t.box_yaw = static_cast<float>(wrap(d.yaw_rad + odometry_.yaw_rad));
    t.box_x = z.x;
    t.box_y = z.y;
    t.trail = slot;
    Trail& tr = trails_[static_cast<std::size_t>(slot)];
    tr.in_use = true;
    tr.alive = true;
    tr.moving = false;
    tr.track_id = t.id;
    tr.count = 0;
    append_trail(t, stamp_ns);
    ++stats_.tracks_started;
  }

  stats_.active = active_;
  stats_.moving = 0;
  for (int i = 0; i < active_; ++i) stats_.moving += tracks_[static_cast<std::size_t>(i)].moving ? 1 : 0;
  stats_.lost_trails = 0;
  for (const Trail& t : trails_) stats_.lost_trails += (t.in_use && !t.alive) ? 1 : 0;
}

int Tracker::predict(const Track& t, std::span<TrailEntry> out) const {
  if (!t.moving || t.cls != ObjectClass::Vehicle) return 0;
  const int n = std::min(steps_, static_cast<int>(out.size()));
  const double v = t.speed();
  const double dt = config_.prediction_step_s;
  double x = t.x(0), y = t.x(1), th = t.heading_known ? t.heading : std::atan2(t.x(3), t.x(2));
  for (int k = 0; k < n; ++k) {
    // eq. 6.4: each step moves dt * v along the heading, which turns by dt * turn rate
    x += dt * v * std::cos(th);
    y += dt * v * std::sin(th);
    th = wrap(th + dt * t.turn_rate);
    TrailEntry& e = out[static_cast<std::size_t>(k)];
    e.x_m = x;
    e.y_m = y;
    e.yaw_rad = th;
    e.speed_mps = static_cast<float>(v);
    e.length_m = t.length_m;
    e.width_m = t.width_m;
    e.u = static_cast<float>(std::max(1.0 - (k + 1) * dt / config_.max_prediction_s, 0.0));
  }
  return n;
}

int Tracker::thinned_prediction(const Track& t) const {
  const int n = predict(t, prediction_);
  // Boxes less than half a length apart along a straight path overlap by more than half: of
  // such a run the first (largest u) and the last are kept, so the union stays the same.
  int kept = 0;
  for (int k = 0; k < n; ++k) {
    const TrailEntry& e = prediction_[static_cast<std::size_t>(k)];
    if (kept > 0 && k + 1 < n && adds_nothing(prediction_[static_cast<std::size_t>(kept - 1)], e)) continue;
    prediction_[static_cast<std::size_t>(kept++)] = e;
  }
  return kept;
}

void Tracker::trail_prior(const GridGeometry& geometry, std::span<float> out) {
  const auto cells = static_cast<std::size_t>(geometry.num_cells());
  if (out.size() != cells) throw std::invalid_argument("tracking.tracker: trail_prior needs one value per cell");
  if (stamp_.size() != cells) {  // first call with this geometry (start-up)
    stamp_.assign(cells, 0);
    best_u_.assign(cells, 0.0F);
    stamp_serial_ = 0;
  }
  std::fill(out.begin(), out.end(), 0.0F);
  const egomotion::Pose2d to_current = current_from_odometry();
  auto next_serial = [this]() {
    if (++stamp_serial_ == std::numeric_limits<std::int32_t>::max()) {
      std::fill(stamp_.begin(), stamp_.end(), 0);
      stamp_serial_ = 1;
    }
    return stamp_serial_;
  };
  auto draw = [&](ObjectClass cls, const TrailEntry& e, std::int32_t serial, bool prediction) {
    cover(geometry, to_current, cls, e, [&](int c) {
      const auto cu = static_cast<std::size_t>(c);
      if (stamp_[cu] != serial) {
        stamp_[cu] = serial;
        if (prediction) best_u_[cu] = e.u;
        else out[cu] += 1.0F;  // i() of eq. 6.7: once per trail
      } else if (prediction) {
        best_u_[cu] = std::max(best_u_[cu], e.u);
      }
    });
  };
  for (const Trail& t : trails_) {
    if (!t.in_use || !t.moving || t.count == 0) continue;
    const std::int32_t serial = next_serial();
    // a vehicle's boxes half a length apart already cover its path: the entries between add
    // (almost) no cell, so they are skipped (the last one is always drawn)
    const TrailEntry* drawn = nullptr;
    for (int k = 0; k < t.count; ++k) {
      const TrailEntry& e = t.entries[static_cast<std::size_t>(k)];
      if (drawn != nullptr && k + 1 < t.count && t.cls == ObjectClass::Vehicle && adds_nothing(*drawn, e)) continue;
      draw(t.cls, e, serial, false);
      drawn = &e;
    }
  }
  for (int i = 0; i < active_; ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    const int n = thinned_prediction(t);
    if (n == 0) continue;
    const std::int32_t serial = next_serial();
    for (int k = 0; k < n; ++k) draw(t.cls, prediction_[static_cast<std::size_t>(k)], serial, true);
    // add each cell's weight once: the earliest (largest u) step over it
    for (int k = 0; k < n; ++k) {
      cover(geometry, to_current, t.cls, prediction_[static_cast<std::size_t>(k)], [&](int c) {
        const auto cu = static_cast<std::size_t>(c);
        if (stamp_[cu] == serial) {
          out[cu] += best_u_[cu];
          stamp_[cu] = -serial;  // added
        }
      });
    }
  }
}

void Tracker::mask_moving(const GridGeometry& geometry, std::span<Terrain> labels) const {
  if (labels.size() != static_cast<std::size_t>(geometry.num_cells())) {
    throw std::invalid_argument("tracking.tracker: mask_moving needs one label per cell");
  }
  const egomotion::Pose2d to_current = current_from_odometry();
  for (int i = 0; i < active_; ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    if (!t.moving || t.misses > 0) continue;  // where it was seen this scan
    TrailEntry e = entry_of(t);
    e.yaw_rad = t.box_yaw;  // the cells it covers: its box as seen
    cover(geometry, to_current, t.cls, e, [&](int c) { labels[static_cast<std::size_t>(c)] = Terrain::Unknown; });
  }
}

egomotion::Pose2d Tracker::current_pose(const Track& t) const {
  const egomotion::Pose2d to_current = current_from_odometry();
  const TrailEntry e = entry_of(t);
  const Point2 p = apply(to_current, e.x_m, e.y_m);
  return {p.x, p.y, wrap(e.yaw_rad + to_current.yaw_rad)};
}

Eigen::Vector2d Tracker::current_velocity(const Track& t) const {
  const double yaw = current_from_odometry().yaw_rad;
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * t.x(2) - s * t.x(3), s * t.x(2) + c * t.x(3)};
}

void Tracker::overlay(const GridGeometry& geometry, std::span<terrain::Overlay> out) const {
  if (out.size() != static_cast<std::size_t>(geometry.num_cells())) {
    throw std::invalid_argument("tracking.tracker: overlay needs one code per cell");
  }
  std::fill(out.begin(), out.end(), terrain::Overlay::None);
  const egomotion::Pose2d to_current = current_from_odometry();
  auto paint = [&](ObjectClass cls, const TrailEntry& e, terrain::Overlay code) {
    cover(geometry, to_current, cls, e, [&](int c) { out[static_cast<std::size_t>(c)] = code; });
  };
  for (int i = 0; i < active_; ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    const int n = thinned_prediction(t);
    for (int k = 0; k < n; ++k) paint(t.cls, prediction_[static_cast<std::size_t>(k)], terrain::Overlay::Prediction);
  }
  for (const Trail& t : trails_) {
    if (!t.in_use || !t.moving) continue;
    for (int k = 0; k < t.count; ++k) {
      // a trail is drawn as its path (a cell wide), the object itself as its box
      TrailEntry e = t.entries[static_cast<std::size_t>(k)];
      e.length_m = e.width_m = 0.0F;
      paint(ObjectClass::Pedestrian, e, terrain::Overlay::Track);
    }
  }
  for (int i = 0; i < active_; ++i) {
    const Track& t = tracks_[static_cast<std::size_t>(i)];
    if (t.moving) paint(t.cls, entry_of(t), terrain::Overlay::Track);
  }
}

}  // namespace terraind::tracking
