// BM_VirtualScan_Kitti: the virtual scan of a real HDL-64E scan (SemanticKITTI 00/000000,
// about 124,000 points; thesis 4.5 after [PT09]). BM_Icp2d_Kitti: 2D ICP of the next scan's
// virtual scan onto it from no guess (eq. 4.8-4.11). Both run on the perception thread once
// per scan, inside the 67 ms budget. BM_Ekf_ScanOfImuAndGps: the EKF's inputs of one scan and
// its motion to the scan (the egomotion thread, with egomotion.imu / gps).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "terraind/pipeline/egomotion/virtual_scan.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"

using namespace terraind;

namespace {

std::vector<Point> scan(int i) {
  return files::read_kitti_scan(std::string(TERRAIND_DATA_DIR) + "/semantickitti/sequences/00/velodyne/00000" +
                                std::to_string(i) + ".bin");
}

void BM_VirtualScan_Kitti(benchmark::State& state) {
  const auto pts = scan(0);
  egomotion::VirtualScanBuilder b({}, pts.size());
  std::size_t valid = 0;
  for (auto _ : state) {
    valid = b.build(pts).valid;
    benchmark::DoNotOptimize(valid);
  }
  state.counters["points"] = static_cast<double>(pts.size());
  state.counters["rays_valid"] = static_cast<double>(valid);
}
BENCHMARK(BM_VirtualScan_Kitti)->Unit(benchmark::kMillisecond);

void BM_Icp2d_Kitti(benchmark::State& state) {
  const auto p = scan(0), q = scan(1);
  egomotion::VirtualScanBuilder bp({}, p.size()), bq({}, q.size());
  const auto& vp = bp.build(p);
  const auto& vq = bq.build(q);
  egomotion::Icp2d icp({}, 4096);
  egomotion::Icp2dResult r;
  for (auto _ : state) {
    icp.set_reference(vp.xs(), vp.ys());
    r = icp.align(vq.xs(), vq.ys(), {});
    benchmark::DoNotOptimize(r);
  }
  state.counters["iterations"] = r.iterations;
  state.counters["matches"] = static_cast<double>(r.matches);
}
BENCHMARK(BM_Icp2d_Kitti)->Unit(benchmark::kMillisecond);

}  // namespace

// The EKF's work per scan in the egomotion thread: a 100 Hz IMU's rates and attitude and a
// 10 Hz GPS fix for one 0.1 s scan (10 rates, 10 attitudes, 1 fix), then the prediction of a
// copy to the scan stamp and the sensor's motion (Navigator::motion_to_scan).
void BM_Ekf_ScanOfImuAndGps(benchmark::State& state) {
  namespace ego = terraind::egomotion;
  ego::Navigator nav(ego::NavigatorConfig{});
  std::int64_t t = 0;
  double yaw = 0.0;
  ego::Pose2d motion;
  std::size_t told = 0;
  for (auto _ : state) {
    for (int k = 0; k < 10; ++k) {
      t += 10'000'000;
      yaw += 0.001;
      benchmark::DoNotOptimize(nav.feed({ego::NavKind::Rates, t, {0.0, 0.0, 0.1}, 0.0, 0.0}));
      benchmark::DoNotOptimize(nav.feed({ego::NavKind::Attitude, t, {0.0, 0.0, yaw}, 0.01, 0.02}));
    }
    benchmark::DoNotOptimize(nav.feed({ego::NavKind::Fix, t, {57.68 + 1e-6 * static_cast<double>(t) * 1e-9, 11.88, 50.0}, 2.0, 4.0}));
    benchmark::DoNotOptimize(nav.feed({ego::NavKind::Speed, t, {8.0, 0.0, 0.0}, 0.3, 0.0}));
    if (nav.motion_to_scan(t + 5'000'000, motion)) ++told;
  }
  // Share of the scans the navigator gave a motion for (all but the first).
  state.counters["told_share"] = static_cast<double>(told) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Ekf_ScanOfImuAndGps)->Unit(benchmark::kMicrosecond);

// BM_Tracking_FullTables: the tracker at its limits, as a bound for the deadline: 128 tracks
// (max_tracks) all moving, 64 lost trails of 256 entries each inside the 60x60 m grid, 256
// detections a scan (max_detections); one iteration is update + trail_prior + overlay.
void BM_Tracking_FullTables(benchmark::State& state) {
  namespace tk = terraind::tracking;
  tk::TrackerConfig cfg;
  cfg.min_evidence_cells = 0;
  tk::Tracker t(cfg);
  const terraind::GridGeometry g = terraind::GridGeometry::from_size(60.0, 0.51282);
  std::vector<float> prior(static_cast<std::size_t>(g.num_cells()));
  std::vector<terraind::terrain::Overlay> overlay(static_cast<std::size_t>(g.num_cells()));
  auto det = [](double x, double y) {
    tk::Detection d;
    d.x_m = static_cast<float>(x);
    d.y_m = static_cast<float>(y);
    d.length_m = 4.4F;
    d.width_m = 1.8F;
    d.top_m = 1.5F;
    d.cls = tk::ObjectClass::Vehicle;
    return d;
  };
  const terraind::egomotion::Pose2d still{};
  std::int64_t stamp = 0;
  std::vector<tk::Detection> dets;
  // 64 cars drive 25 m along rows of the grid and leave (their trails stay), then 128 drive on
  for (int phase = 0; phase < 2; ++phase) {
    const int n = phase == 0 ? 64 : 128;
    for (int k = 0; k < 60; ++k) {
      dets.clear();
      for (int i = 0; i < n; ++i) dets.push_back(det(-25.0 + 0.45 * k + (i % 4) * 0.2, -28.0 + 0.44 * i));
      t.update(dets, stamp += 100'000'000, &still);
    }
    if (phase == 0) {
      for (int k = 0; k < 7; ++k) t.update({}, stamp += 100'000'000, &still);  // lost: trails kept
    }
  }
  while (dets.size() < 256) dets.push_back(det(29.0, 29.0 - 0.1 * static_cast<double>(dets.size())));
  int k = 60;
  for (auto _ : state) {
    for (int i = 0; i < 128; ++i) dets[static_cast<std::size_t>(i)] = det(-25.0 + 0.45 * k + (i % 4) * 0.2, -28.0 + 0.44 * i);
    ++k;
    t.update(dets, stamp += 100'000'000, &still);
    t.trail_prior(g, prior);
    t.overlay(g, overlay);
    benchmark::DoNotOptimize(prior.data());
  }
  state.counters["tracks"] = static_cast<double>(t.stats().active);
  state.counters["moving"] = static_cast<double>(t.stats().moving);
  state.counters["lost_trails"] = static_cast<double>(t.stats().lost_trails);
}
// 50 iterations: the cars stay inside the grid (x from 2 to 25 m).
BENCHMARK(BM_Tracking_FullTables)->Unit(benchmark::kMillisecond)->Iterations(50);
