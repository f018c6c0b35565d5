// BM_VirtualScan_Kitti: the virtual scan of a real HDL-64E scan (SemanticKITTI 00/000000,
// about 124,000 points; thesis 4.5 after [PT09]). BM_Icp2d_Kitti: 2D ICP of the next scan's
// virtual scan onto it from no guess (eq. 4.8-4.11). Both run on the perception thread once
// per scan, inside the 67 ms budget. BM_Ekf_ScanOfImuAndGps: the EKF's inputs of one scan and
// its motion to the scan (the egomotion thread, with egomotion.imu / gps).
#include <benchmark/benchmark.h>

#include <string>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "terraind/pipeline/egomotion/virtual_scan.hpp"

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
