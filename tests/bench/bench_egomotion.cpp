// BM_VirtualScan_Kitti: the virtual scan of a real HDL-64E scan (SemanticKITTI 00/000000,
// about 124,000 points; thesis 4.5 after [PT09]). BM_Icp2d_Kitti: 2D ICP of the next scan's
// virtual scan onto it from no guess (eq. 4.8-4.11). Both run on the perception thread once
// per scan, inside the 67 ms budget.
#include <benchmark/benchmark.h>

#include <string>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/egomotion/icp2d.hpp"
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
