// libFuzzer target for the terrain classifier (pipeline/terrain/classifier.hpp), fed as the
// scan assembler and `terraind classify` feed it: any input is a sequence of 18-byte points,
// each either raw (coordinates and intensity as raw floats: NaN, infinities, huge numbers,
// denormals, as the bytes make them; the laser index a raw byte) or placed (coordinates from
// 16-bit integers inside and around the 20 m grid, an intensity 0-1, a laser 0-63), so that
// the features, the ground surface, the rules and the sampler see cells with data. A flag
// ends the scan after a point: up to four scans per input through one classifier, which keeps
// its state from scan to scan (the warm start, the intensity rescale window). After every
// scan: one code 0-3 per point, Unknown for a point in no cell; the point counts add up;
// every grid label valid, Unknown where a cell is never sampled; every measured feature of a
// cell with features finite; and the sampler either ran or said why not. The classifier's
// configuration is the shipped HDL-64E one's (rules, ground surface, self-filter, blind zone)
// on a 20 m grid, with all twelve feature kinds. Between the features and the sampler, as the
// daemon's classify stage does it, the scan is registered against the one before (virtual
// scan and ICP, from a guess the scan's last record may give, raw floats included), the
// scan's moving objects are extracted, the change maps and the tracker updated with the
// registered motion (else one the last record gives, or none: egomotion lost, the label
// memory forgotten), the trail prior and the carried labels handed to the sampler; after it
// the labels, less the moving objects' cells, are remembered. A registered motion must be
// finite and within the believable step, the detections finite boxes on the grid, the
// clusters and change counts in range, the tracks finite.
// Built by tests/fuzz/CMakeLists.txt under -DTERRAIND_FUZZ=ON.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <numbers>
#include <vector>

#include "terraind/pipeline/egomotion/label_memory.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/tracking/objects.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"
#include "fuzz_util.hpp"

namespace tt = terraind::terrain;
namespace tk = terraind::tracking;
namespace ego = terraind::egomotion;

using terraind::fuzz::check;
using terraind::fuzz::f32;

namespace {

std::int16_t i16(const std::uint8_t* p) {
  std::int16_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

tt::Model all_features_model() {
  tt::Model m;
  m.num_features = tt::kNumFeatureKinds;
  for (int k = 0; k < tt::kNumFeatureKinds; ++k) m.features[static_cast<std::size_t>(k)] = static_cast<tt::Feature>(k);
  m.gaussians.num_features = m.num_features;
  // Street, Rough, Obstacle: smooth and low, rougher, high (log units where the feature is a log)
  const std::array<float, 3> shape{-6.0F, -4.5F, -1.5F}, bright{0.25F, 0.32F, 0.28F};
  for (int l = 1; l <= 3; ++l) {
    const auto lu = static_cast<std::size_t>(l);
    const float s = shape[lu - 1];
    m.gaussians.mean[lu] = {s, s + 3.0F, s + 3.5F, bright[lu - 1], s + 4.0F, s + 4.5F, bright[lu - 1],
                            s + 3.0F, s - 0.5F, s - 0.5F, s + 4.0F, 0.1F * static_cast<float>(l)};
    m.gaussians.stddev[lu].fill(0.8F);
    m.gaussians.stddev[lu][3] = m.gaussians.stddev[lu][6] = 0.08F;
    m.gaussians.unmeasured[lu] = {0.3F, 0.3F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.1F, 0.1F, 0.0F, 0.1F};
  }
  m.intensity_scan_mean = 0.29F;
  return m;
}

tt::ClassifierConfig shipped_like_config() {
  tt::ClassifierConfig c;
  c.geometry = terraind::GridGeometry::from_size(20.0, 0.51282);
  c.self_filter = {true, -1.8F, 2.7F, -1.7F, 1.6F, -1.05F, -0.35F};
  c.intensity_rescale_scans = 3;
  c.shape_min_points = 6;
  c.ground_radius_m = 5.0;
  c.ground_seed_m = 0.05;
  c.ground_rise_m = 0.2;
  c.point_ground_m = 0.12;
  c.plane_ground_m = 0.08;
  c.point_obstacle_m = 0.3;
  c.cell_obstacle_m = 0.55;
  c.flat_ground_m = 0.05;
  c.edge_obstacle_m = 0.25;
  c.blind_radius_m = 3.5;
  c.beta = 0.4F;
  c.label_bias = {0.2F, 0.0F, 0.5F};
  c.schedule.sweeps = 8;
  c.schedule.warm_start = true;
  c.threads = 1;
  c.runs = 3;
  c.max_points = 4096;
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kRecord = 18;
  constexpr int kMaxScans = 4;
  const tt::ClassifierConfig cfg = shipped_like_config();
  // A classifier per input: its state (warm start, rescale window) starts afresh, so a crash
  // reproduces from its input alone.
  auto classifier = std::make_unique<tt::TerrainClassifier>(cfg, all_features_model());
  const int n = cfg.geometry.cells;
  const auto cells_u = static_cast<std::size_t>(n * n);
  // The classify stage's tracking and carry-over, as stage_factory.cpp wires them.
  tk::ObjectExtractor objects(cfg.geometry, tk::ObjectConfig{}, cfg.max_points);
  tk::ChangeMaps change(cfg.geometry);
  static tk::Tracker* tracker = nullptr;  // one per process: its tables are large
  if (tracker == nullptr) {
    tk::TrackerConfig tc;
    tc.max_tracks = 8;
    tc.max_detections = 16;
    tc.max_lost_trails = 4;
    tc.trail_capacity = 8;
    tracker = new tk::Tracker(tc);
  }
  tracker->reset();
  ego::LabelMemory memory(cfg.geometry, ego::LabelMemoryConfig{});
  // fewer matches than the shipped 30 suffice: a few hundred points give few bearings
  static const ego::ScanMatcherConfig match_cfg = [] {
    ego::ScanMatcherConfig m;
    m.icp.min_matches = 6;
    return m;
  }();
  ego::ScanMatcher matcher(match_cfg, cfg.max_points);
  ego::Pose2d guess{};
  bool have_guess = false;
  std::vector<float> prior(cells_u, 0.0F);
  std::vector<terraind::Terrain> record(cells_u, terraind::Terrain::Unknown);
  std::vector<terraind::Point> points;
  std::vector<std::uint8_t> out;
  int scans = 0;
  ego::Pose2d motion{};
  bool motion_ok = false;
  const std::function<void()> before_problem = [&] {
    const ego::MotionEstimate& e = matcher.match(points, have_guess ? &guess : nullptr);
    check(e.scan_points <= static_cast<std::size_t>(matcher.config().virtual_scan.rays));
    if (e.status == ego::MotionStatus::Ok) {
      const ego::Pose2d& p = e.previous_from_current;
      check(std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad));
      check(std::hypot(p.x_m, p.y_m) <= matcher.config().max_step_m + 1e-9);
      check(std::abs(p.yaw_rad) <= matcher.config().max_step_deg * std::numbers::pi / 180.0 + 1e-9);
      check(std::isfinite(e.icp.rms_m) && e.icp.rms_m <= matcher.config().max_rms_m);
      motion = p;
      motion_ok = true;
    }
    if (motion_ok) memory.advance(motion);
    else memory.reset();
    classifier->set_carried(memory.carried(), 0.5F);
    const std::span<const tk::Detection> d = objects.extract(points, *classifier);
    const tk::ObjectStats& os = objects.stats();
    check(os.object_points >= 0 && static_cast<std::size_t>(os.object_points) <= points.size());
    check(os.detections >= 0 && os.detections <= os.clusters && d.size() == static_cast<std::size_t>(os.detections));
    for (const std::int32_t k : objects.cluster_of_cell()) check(k >= -1 && k < os.clusters);
    const ego::Pose2d* m = motion_ok ? &motion : nullptr;
    change.update(objects, *classifier, m);
    for (const tk::Detection& det : d) {
      check(std::isfinite(det.x_m) && std::isfinite(det.y_m) && std::isfinite(det.yaw_rad));
      check(std::isfinite(det.length_m) && det.length_m >= det.width_m && det.width_m >= 0.0F);
      check(std::isfinite(det.top_m));
      check(det.cluster >= 0 && det.cluster < os.clusters);
      check(det.ix0 >= 0 && det.ix0 <= det.ix1 && det.ix1 < n && det.iy0 >= 0 && det.iy0 <= det.iy1 && det.iy1 < n);
      const int fresh = change.newly_occupied(objects, det);
      check(fresh >= 0 && fresh <= n * n);
    }
    tracker->update(d, static_cast<std::int64_t>(scans) * 100'000'000, m, &objects, &change);
    for (const tk::Track& k : tracker->tracks()) check(k.x.allFinite() && k.P.allFinite());
    tracker->trail_prior(cfg.geometry, prior);
    classifier->set_trail_prior(prior);  // throws, and so fails, on a value not finite and >= 0
  };
  auto classify = [&] {
    out.assign(points.size(), 0xFF);
    const tt::ScanStats& st = classifier->classify(points, out, &before_problem);
    std::copy(classifier->grid().labels.begin(), classifier->grid().labels.end(), record.begin());
    tracker->mask_moving(cfg.geometry, record);
    memory.record(record, classifier->problem().state);
    check(memory.carried_cells() >= 0 && memory.carried_cells() <= n * n);
    const std::span<const std::int32_t> cells = classifier->point_cells();
    check(st.points == points.size());
    check(st.no_return + st.bad_intensity + st.beyond_range + st.self_filtered + st.in_grid + st.dropped <= st.points);
    for (std::size_t i = 0; i < points.size(); ++i) {
      check(out[i] <= 3);
      if (i >= cells.size() || cells[i] < 0) check(out[i] == 0);
      else check(cells[i] < n * n);
    }
    const auto& grid = classifier->grid();
    const auto& problem = classifier->problem();
    int with_points = 0;
    for (int c = 0; c < n * n; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      check(static_cast<unsigned>(grid.labels[cu]) <= 3U);
      if (problem.state[cu] == terraind::mrf::CellState::Fixed) check(grid.labels[cu] == terraind::Terrain::Unknown);
      with_points += classifier->cell_count(c) > 0 ? 1 : 0;
      if (!classifier->has_features(c)) continue;
      const auto f = classifier->all_features(c);
      for (int k = 0; k < tt::kNumFeatureKinds; ++k) {
        const auto kind = static_cast<tt::Feature>(k);
        if (classifier->feature_measured(c, kind)) check(std::isfinite(f[static_cast<std::size_t>(k)]));
      }
    }
    check(st.data_cells <= with_points);
    check(st.sampler_status == terraind::mrf::ProblemStatus::Ok);  // the classifier built a valid problem
    check(std::isfinite(st.intensity_rescale) && st.intensity_rescale > 0.0F);
    points.clear();
    ++scans;
  };
  for (std::size_t at = 0; at + kRecord <= size && scans < kMaxScans; at += kRecord) {
    const std::uint8_t* r = data + at;
    terraind::Point p;
    if ((r[0] & 1) != 0) {
      p.x_m = f32(r + 1);
      p.y_m = f32(r + 5);
      p.z_m = f32(r + 9);
      p.intensity = f32(r + 13);
      p.laser = r[17];
    } else {
      p.x_m = static_cast<float>(i16(r + 1)) / 2900.0F;  // +-11.3 m: the 20 m grid and around it
      p.y_m = static_cast<float>(i16(r + 5)) / 2900.0F;
      p.z_m = static_cast<float>(i16(r + 9)) / 10000.0F - 1.7F;  // 1.7 m below the sensor +-3.3 m
      p.intensity = static_cast<float>(r[13]) / 255.0F;
      p.laser = static_cast<std::uint8_t>(r[17] & 63U);
      if ((r[17] & 64U) != 0) {
        // A return 0.5-2 m above a ground return at the same place (a wall, a trunk): what
        // the egomotion's virtual scan is made of.
        terraind::Point g = p;
        g.z_m = -1.73F;
        points.push_back(g);
        p.z_m = -1.23F + static_cast<float>(static_cast<std::uint16_t>(i16(r + 9))) / 43690.0F;
      }
    }
    p.azimuth_cdeg = static_cast<std::uint16_t>(r[14] | ((r[15] & 0x7F) << 8)) % 36000U;
    points.push_back(p);
    if ((r[0] & 2) != 0) {
      // This record also gives the motion since the scan before: up to 2 m and 0.3 rad, or
      // none (flag 4: egomotion lost).
      motion_ok = (r[0] & 4) == 0;
      motion = {static_cast<std::int8_t>(r[16]) / 64.0, static_cast<std::int8_t>(r[12]) / 64.0,
                static_cast<std::int8_t>(r[8]) / 420.0};
      // ... and the guess the registration starts from (flag 8; the EKF's prediction in the
      // daemon): this point's raw floats, as a broken prediction could make them.
      have_guess = (r[0] & 8) != 0;
      guess = {f32(r + 1), f32(r + 5), f32(r + 9)};
      const std::vector<terraind::Point> seen = points;
      classify();
      if ((r[0] & 16) != 0 && scans < kMaxScans) {
        // Flag 16: the same scene again, seen from `motion` further on (a current point p maps
        // to R p + t in the scan before), so that the registration has something to find.
        const double c = std::cos(motion.yaw_rad), sn = std::sin(motion.yaw_rad);
        for (terraind::Point q : seen) {
          const double dx = q.x_m - motion.x_m, dy = q.y_m - motion.y_m;
          q.x_m = static_cast<float>(c * dx + sn * dy);
          q.y_m = static_cast<float>(-sn * dx + c * dy);
          points.push_back(q);
        }
        motion_ok = false;  // only what the registration finds
        have_guess = false;
        classify();
      }
    }
  }
  if (!points.empty() && scans < kMaxScans) classify();
  return 0;
}
