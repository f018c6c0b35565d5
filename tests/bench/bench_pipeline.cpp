// BM_Pipeline_<Input>: the whole per-scan pipeline of the daemon (the Perception object that
// `terraind run` and `terraind replay` use), decoded points to drive command.
//   BM_Pipeline_KittiHdl64e       SemanticKITTI sequence 00 scans (HDL-64E, about 124,000 points),
//                                 replayed as points: egomotion -> classify -> plan -> command
//                                 (the example configuration: ICP egomotion and carry-over on;
//                                 one scan in ten, the jump from scan 9 back to 0, is lost).
//   BM_Pipeline_KittiHdl64eNoEgomotion  the same with egomotion.source none (what the
//                                 egomotion costs, as a ratio in the same run).
//   BM_Pipeline_KittiHdl64eTraffic / ...Tracking  sequence 04 (traffic) without and with
//                                 tracking.enabled (moving objects and their trail prior).
//   BM_Pipeline_Hdl32eRevolution  the real HDL-32E capture hdl32e-monterey.pcap, datagram by
//                                 datagram: decode -> assemble -> classify -> plan -> command;
//                                 one iteration is the whole capture (17 full revolutions).
//   BM_Pipeline_Vlp16Revolution   the same for the real VLP-16 capture vlp16-90deg.pcap with
//                                 vlp16.yaml (50 full revolutions indoors).
// Counters (from the pipeline's own per-scan histograms, CPU time of the perception thread):
// cpu_ms_p50/p99 per scan and per stage, budget_share_p99 = p99 CPU per scan / 67 ms deadline;
// and process_cpu_ms_per_scan: CPU time of the whole process (perception thread + the sampler's
// worker pool) per scan, mean over the run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "test_data.hpp"

namespace {

using namespace terraind;
namespace fs = std::filesystem;

fs::path scratch() {
  auto d = fs::temp_directory_path() / "terraind-bench-pipeline";
  fs::create_directories(d);
  return d;
}

/// The shipped model, or one trained now (in-process `terraind train`) while none is shipped.
fs::path model_file() {
  const auto shipped = test::source_dir() / "config/models/hdl64e-semantickitti.yaml";
  if (fs::exists(shipped)) return shipped;
  const auto out = scratch() / "model.yaml";
  if (fs::exists(out)) return out;
  std::vector<std::string> a = {
      "terraind", "train", "--config",
      (test::source_dir() / "config/examples/hdl64e-kitti.yaml").string(), "--set", "model.path=",
      "--label-map", (test::source_dir() / "config/labels/semantickitti.yaml").string(), "--scan",
      test::data("semantickitti/sequences/00/velodyne/000000.bin").string(), "--labels",
      test::data("semantickitti/sequences/00/labels/000000.label").string(), "--out", out.string()};
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  if (cmd::train(static_cast<int>(argv.size()), argv.data()) != 0) return {};
  return out;
}

std::int64_t process_cpu_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Rig {
  config::Config cfg;
  PipelineMetrics metrics;
  RtLog log{1024, LogLevel::Warn};
  std::unique_ptr<TripleBuffer<daemon::GridSnapshot>> grids;
  std::unique_ptr<daemon::Perception> perception;

  Rig(const char* example, const fs::path& model, std::vector<std::string> overrides = {}) {
    overrides.push_back("model.path=" + model.string());
    cfg = config::load_file(test::source_dir() / "config/examples" / example, overrides);
    daemon::StageOptions so;
    so.replay = true;  // command frames to a can-utils log file
    so.command_log = scratch() / "commands.log";
    daemon::Stages st = daemon::make_stages(cfg, so);
    grids = std::make_unique<TripleBuffer<daemon::GridSnapshot>>(
        daemon::Perception::snapshot_prototype(cfg, st));
    perception = std::make_unique<daemon::Perception>(cfg, std::move(st), metrics, log, grids.get());
  }

  std::int64_t process_cpu0 = process_cpu_ns();

  void report(benchmark::State& state) const {
    const double scans = static_cast<double>(metrics.stage(Stage::EndToEnd).cpu.count());
    if (scans > 0) {
      state.counters["process_cpu_ms_per_scan"] =
          static_cast<double>(process_cpu_ns() - process_cpu0) * 1e-6 / scans;
    }
    const auto ms = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-6; };
    const StageStats& e2e = metrics.stage(Stage::EndToEnd);
    state.counters["scans"] = static_cast<double>(e2e.cpu.count());
    state.counters["cpu_ms_p50"] = ms(e2e.cpu.quantile_ns(0.5));
    state.counters["cpu_ms_p99"] = ms(e2e.cpu.quantile_ns(0.99));
    state.counters["budget_share_p99"] = ms(e2e.cpu.quantile_ns(0.99)) / cfg.pipeline.deadline_ms;
    for (Stage s : {Stage::Decode, Stage::Assemble, Stage::Classify, Stage::Plan, Stage::Command}) {
      const StageStats& st = metrics.stage(s);
      if (!st.present || st.cpu.count() == 0) continue;
      state.counters[std::string(stage_name(s)) + "_cpu_ms_p99"] = ms(st.cpu.quantile_ns(0.99));
    }
  }
};

void kitti_pipeline(benchmark::State& state, const std::vector<std::string>& overrides,
                    const char* sequence = "00") {
  const fs::path model = model_file();
  if (model.empty()) {
    state.SkipWithError("no feature model (training failed)");
    return;
  }
  Rig rig("hdl64e-kitti.yaml", model, overrides);
  std::vector<std::vector<Point>> scans;
  const fs::path dir = test::data(std::string("semantickitti/sequences/") + sequence + "/velodyne");
  for (int i = 0; i < 10; ++i) {
    char n[16];
    std::snprintf(n, sizeof n, "%06d.bin", i);
    if (fs::exists(dir / n)) scans.push_back(files::read_kitti_scan(dir / n));
  }
  if (scans.empty()) {
    state.SkipWithError("no SemanticKITTI scans in ../shared/data");
    return;
  }
  std::uint64_t i = 0;
  rig.process_cpu0 = process_cpu_ns();
  for (auto _ : state) {
    const auto& pts = scans[i % scans.size()];
    daemon::ScanView v{pts.data(), pts.size(), i, static_cast<std::int64_t>(i) * 100'000'000, false};
    rig.perception->on_scan(v, monotonic_ns());
    (void)rig.grids->take();
    ++i;
  }
  rig.report(state);
  state.counters["points"] = static_cast<double>(scans[0].size());
  state.counters["egomotion_matched"] = static_cast<double>(rig.metrics.egomotion_matched.get());
  state.counters["egomotion_lost"] = static_cast<double>(rig.metrics.egomotion_lost.get());
  if (rig.cfg.tracking.enabled) {
    state.counters["tracks_confirmed"] = static_cast<double>(rig.metrics.tracks_confirmed.get());
    state.counters["detections_per_scan"] =
        static_cast<double>(rig.metrics.detections.get()) / std::max(1.0, state.counters["scans"].value);
  }
}

void BM_Pipeline_KittiHdl64e(benchmark::State& state) { kitti_pipeline(state, {}); }
BENCHMARK(BM_Pipeline_KittiHdl64e)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_Pipeline_KittiHdl64eNoEgomotion(benchmark::State& state) {
  kitti_pipeline(state, {"egomotion.source=none", "tracking.enabled=false"});
}
BENCHMARK(BM_Pipeline_KittiHdl64eNoEgomotion)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// Sequence 04 (traffic both ways) without and with the moving-object tracker and its trail
// prior (tracking.enabled): what detection, tracking and the prior cost, as a ratio in one run.
void BM_Pipeline_KittiHdl64eTraffic(benchmark::State& state) {
  kitti_pipeline(state, {"tracking.enabled=false"}, "04");
}
BENCHMARK(BM_Pipeline_KittiHdl64eTraffic)->Unit(benchmark::kMillisecond)->MinTime(2.0);
void BM_Pipeline_KittiHdl64eTracking(benchmark::State& state) {
  kitti_pipeline(state, {"tracking.enabled=true"}, "04");
}
BENCHMARK(BM_Pipeline_KittiHdl64eTracking)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// BM_Classify_RellisOs1 / ...OneRun: the RELLIS-3D Ouster OS1-64 scan (131,072 points,
// off-road) through the terrain classifier of rellis-os1.yaml and its model, what
// `terraind classify` runs per scan: as shipped (mrf.runs 9, the consensus of nine annealing
// runs) and with one run, the cost of the consensus as a ratio in one run. Counters: mrf_ms
// (the sampler stage, wall) and process CPU per scan.
void rellis_classify(benchmark::State& state, const std::vector<std::string>& overrides) {
  const fs::path scan = test::data("rellis3d-00000/000104.bin");
  if (!fs::exists(scan)) {
    state.SkipWithError("no RELLIS-3D scan in ../shared/data");
    return;
  }
  const config::Config cfg = config::load_file(test::source_dir() / "config/examples/rellis-os1.yaml", overrides);
  terrain::TerrainClassifier c(setup::classifier_config(cfg),
                               config::load_model_file(test::source_dir() / "config/models/os1-rellis.yaml"));
  const std::vector<Point> pts = files::read_kitti_scan(scan);
  std::vector<std::uint8_t> labels(pts.size());
  double mrf_ms = 0.0;
  const std::int64_t cpu0 = process_cpu_ns();
  for (auto _ : state) {
    mrf_ms += c.classify(pts, labels).times.mrf_ms;
    benchmark::DoNotOptimize(labels.data());
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["mrf_ms"] = mrf_ms / n;
  state.counters["process_cpu_ms_per_scan"] = static_cast<double>(process_cpu_ns() - cpu0) * 1e-6 / n;
  state.counters["runs"] = static_cast<double>(cfg.mrf.runs);
}

void BM_Classify_RellisOs1(benchmark::State& state) { rellis_classify(state, {}); }
BENCHMARK(BM_Classify_RellisOs1)->Unit(benchmark::kMillisecond)->MinTime(2.0);
void BM_Classify_RellisOs1OneRun(benchmark::State& state) { rellis_classify(state, {"mrf.runs=1"}); }
BENCHMARK(BM_Classify_RellisOs1OneRun)->Unit(benchmark::kMillisecond)->MinTime(2.0);

/// A real capture, datagram by datagram, through the configuration's pipeline with its own
/// model (the HDL-64E model where that is missing); one iteration is the whole capture.
void capture_pipeline(benchmark::State& state, const char* config, const char* own_model, const char* pcap) {
  const fs::path own = test::source_dir() / "config/models" / own_model;
  const fs::path model = fs::exists(own) ? own : model_file();
  if (model.empty()) {
    state.SkipWithError("no feature model (training failed)");
    return;
  }
  Rig rig(config, model);
  std::vector<hal::Datagram> packets;
  {
    hal::PcapSource src({.file = test::data(std::string("velodyne/pcap/") + pcap), .dst_port = 2368});
    hal::Datagram d;
    while (src.next(d, 0) == hal::ReadStatus::Ok) packets.push_back(d);
  }
  std::uint64_t scans_before = 0;
  rig.process_cpu0 = process_cpu_ns();
  for (auto _ : state) {
    for (const auto& d : packets) {
      rig.perception->on_packet(d, monotonic_ns(), 0);
      (void)rig.grids->take();
    }
  }
  scans_before = rig.metrics.scans_total.get();
  rig.report(state);
  state.counters["revolutions_per_iteration"] =
      static_cast<double>(scans_before) / static_cast<double>(state.iterations());
}

void BM_Pipeline_Hdl32eRevolution(benchmark::State& state) {
  capture_pipeline(state, "hdl32e.yaml", "hdl32e-semantickitti-thinned.yaml", "hdl32e-monterey.pcap");
}
BENCHMARK(BM_Pipeline_Hdl32eRevolution)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_Pipeline_Vlp16Revolution(benchmark::State& state) {
  capture_pipeline(state, "vlp16.yaml", "vlp16-semantickitti-thinned.yaml", "vlp16-90deg.pcap");
}
BENCHMARK(BM_Pipeline_Vlp16Revolution)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
