// Zero heap allocations per scan in steady state (DESIGN.md "Budgets"): global operator new /
// delete are replaced by counting versions; the real pipeline (Velodyne decoder, scan
// assembler, terrain classifier with the ICP and the EKF fed from a ring of real Xsens
// measurements, DriveCommand frames to the CAN log back-end, the grid hand-over to telemetry,
// the real-time log ring) runs the real HDL-32E capture three times over; after a warm-up of a
// few scans, not one allocation may happen on any thread. Then SemanticKITTI sequence 04 runs
// through the scan path with tracking, where cars are tracked as moving and handed to the
// MRF prior and the planner: none there either, and none again when the CAN bus refuses
// every frame (the log back-end on /dev/full: counted and logged). The HDL-32E part classifies with the
// consensus of three annealing runs (mrf.runs 3), the KITTI part with one.
// Own executable (tests/cmake/daemon.cmake): the replaced operators must not disturb the other
// tests. Usage: terraind_alloc_test MODEL_FILE OUT_DIR
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/daemon/nav_readers.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/scan_folder_source.hpp"
#include "test_data.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<std::uint64_t> g_bytes{0};

void* counted(std::size_t n, std::size_t align) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    g_bytes.fetch_add(n, std::memory_order_relaxed);
  }
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(n == 0 ? 1 : n);
  } else if (::posix_memalign(&p, align, n == 0 ? align : n) != 0) {
    p = nullptr;
  }
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return counted(n, 0); }
void* operator new[](std::size_t n) { return counted(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try { return counted(n, 0); } catch (...) { return nullptr; }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try { return counted(n, 0); } catch (...) { return nullptr; }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

/// SemanticKITTI sequence 04 (traffic both ways) through the scan path with tracking on: the
/// moving tracks reach the MRF prior and the planner (planner.avoid_moving), and from the
/// fourth scan on nothing allocates. With `command_log` /dev/full the bus refuses every frame:
/// each command is counted as failed and logged, and that costs no allocation either.
int kitti_traffic(const char* model, const std::filesystem::path& command_log) {
  const bool refused = command_log == "/dev/full";
  using namespace terraind;
  const config::Config cfg = config::load_file(test::source_dir() / "config/examples/hdl64e-kitti.yaml",
                                               {std::string("model.path=") + model, "tracking.enabled=true"});
  hal::ScanFolderSource src({.path = test::data("semantickitti/sequences/04/velodyne")});
  std::vector<std::vector<Point>> scans(src.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (src.read(i, scans[i]) != hal::ScanReadStatus::Ok) {
      std::fprintf(stderr, "FAIL: %s\n", src.error().c_str());
      return 1;
    }
  }
  daemon::StageOptions so;
  so.replay = true;
  so.command_log = command_log;
  daemon::Stages stages = daemon::make_stages(cfg, so);
  if (!stages.terrain || !stages.planner || !stages.command) {
    std::fprintf(stderr, "FAIL: a stage this test needs is absent\n");
    return 1;
  }
  PipelineMetrics metrics;
  RtLog log(1024, LogLevel::Info);
  daemon::Perception perception(cfg, std::move(stages), metrics, log, nullptr, nullptr, true);
  std::uint64_t objects = 0;
  int bus_errors_logged = 0;
  g_allocations = 0;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    g_counting = i >= 3;
    const daemon::ScanView v{scans[i].data(), scans[i].size(), i, src.info(i).stamp_ns, false};
    perception.on_scan(v, monotonic_ns());
    g_counting = false;
    objects += metrics.plan_moving_objects.get();
    for (const LogRecord* r = log.front(); r != nullptr; r = log.front()) {
      if (r->level == LogLevel::Error && std::string_view(r->text.data()).find("vehicle bus refused") != std::string_view::npos) {
        ++bus_errors_logged;
      }
      log.pop();
    }
  }
  if (refused && (metrics.commands_failed.get() != scans.size() || metrics.commands_total.get() != 0 ||
                  bus_errors_logged != 1)) {
    std::fprintf(stderr, "FAIL: refused bus: %llu commands failed of %zu scans, %llu sent, %d logged\n",
                 static_cast<unsigned long long>(metrics.commands_failed.get()), scans.size(),
                 static_cast<unsigned long long>(metrics.commands_total.get()), bus_errors_logged);
    return 1;
  }
  if (!refused && (metrics.commands_failed.get() != 0 || bus_errors_logged != 0)) {
    std::fprintf(stderr, "FAIL: %llu commands failed on the log bus\n",
                 static_cast<unsigned long long>(metrics.commands_failed.get()));
    return 1;
  }
  std::printf("SemanticKITTI 04%s: %zu scans, %llu tracks shown to move, %llu moving objects handed to the "
              "planner over the scans, %llu allocations from the fourth scan on\n",
              refused ? " (the bus refusing every frame)" : "", scans.size(),
              static_cast<unsigned long long>(metrics.tracks_confirmed.get()),
              static_cast<unsigned long long>(objects), static_cast<unsigned long long>(g_allocations.load()));
  if (metrics.tracks_confirmed.get() == 0 || objects == 0) {
    std::fprintf(stderr, "FAIL: no moving track reached the planner\n");
    return 1;
  }
  if (g_allocations.load() != 0) {
    std::fprintf(stderr, "FAIL: %llu heap allocations with moving tracks\n",
                 static_cast<unsigned long long>(g_allocations.load()));
    return 1;
  }
  std::printf("OK: zero heap allocations with moving tracks\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace terraind;
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL_FILE OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[2];
  std::filesystem::create_directories(out);
  // The EKF's IMU input as the daemon has it: a ring filled by the reader's decoder (here in
  // advance, with the real MTi-G captures 1-4 stamped on the capture's clock; the device is
  // named but not opened: make_stages opens no port).
  const config::Config cfg = config::load_file(
      test::source_dir() / "config/examples/hdl32e.yaml",
      {std::string("model.path=") + argv[1], "egomotion.guess=ekf", "egomotion.imu.device=not-opened",
       "egomotion.imu.gnss=true", "tracking.enabled=true", "mrf.runs=3"});

  // The capture, preloaded (reading the file is not the pipeline's work).
  std::vector<hal::Datagram> packets;
  {
    hal::PcapSource src({.file = test::data("velodyne/pcap/hdl32e-monterey.pcap"), .dst_port = 2368});
    hal::Datagram d;
    while (src.next(d, 0) == hal::ReadStatus::Ok) packets.push_back(d);
  }
  daemon::NavRing imu_ring(4096);
  {
    struct ToRing final : daemon::NavSink {
      daemon::NavRing* ring = nullptr;
      void put(const egomotion::NavMeasurement& m) override { (void)ring->try_push(m); }
    } sink;
    sink.ring = &imu_ring;
    daemon::ImuDecoder dec(cfg.egomotion.imu);
    NavSensorMetrics nm;
    std::int64_t t = packets.front().arrival_ns - 500'000'000;
    for (int k = 1; k <= 4; ++k) {
      std::FILE* f = std::fopen((test::data("imu-xsens-mtdata2/" + std::to_string(k) + "/output.bin")).c_str(), "rb");
      if (f == nullptr) {
        std::fprintf(stderr, "FAIL: no IMU capture %d\n", k);
        return 1;
      }
      std::uint8_t buf[150];
      std::size_t n = 0;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
        dec.feed(std::span<const std::uint8_t>(buf, n), t, sink, nm);
        t += 12'000'000;
      }
      std::fclose(f);
    }
    std::printf("IMU ring: %zu measurements\n", imu_ring.size());
  }
  daemon::StageOptions so;
  so.replay = true;
  so.command_log = out / "commands.log";
  so.nav_rings = {&imu_ring};
  daemon::Stages stages = daemon::make_stages(cfg, so);
  if (!stages.front_end || !stages.terrain || !stages.command) {
    std::fprintf(stderr, "FAIL: a stage this test needs is absent\n");
    return 1;
  }

  PipelineMetrics metrics;
  RtLog log(1024, LogLevel::Info);
  TripleBuffer<daemon::GridSnapshot> grids(daemon::Perception::snapshot_prototype(cfg, stages));
  daemon::Perception perception(cfg, std::move(stages), metrics, log, &grids);

  // Self-check: the counting operator new is the one in use (else the test could not fail).
  g_counting = true;
  {
    auto* probe = new std::vector<int>(16);
    delete probe;
  }
  g_counting = false;
  if (g_allocations.exchange(0) < 2) {
    std::fprintf(stderr, "FAIL: allocation counting is not active\n");
    return 1;
  }
  g_bytes = 0;

  constexpr int kRounds = 3;
  constexpr std::uint64_t kWarmupScans = 3;
  std::uint64_t scans_counted_from = 0;
  for (int round = 0; round < kRounds; ++round) {
    for (const auto& d : packets) {
      if (!g_counting && metrics.scans_total.get() >= kWarmupScans) {
        scans_counted_from = metrics.scans_total.get();
        g_counting = true;
      }
      perception.on_packet(d, monotonic_ns(), 0);
      // The telemetry side of the grid hand-over, as in the daemon (no allocation either).
      (void)grids.take();
      while (log.front() != nullptr) log.pop();
    }
  }
  g_counting = false;
  const std::uint64_t scans = metrics.scans_total.get() - scans_counted_from;
  std::printf("steady state: %llu scans, %llu packets, %llu allocations (%llu bytes)\n",
              static_cast<unsigned long long>(scans),
              static_cast<unsigned long long>(metrics.packets_decoded.get()),
              static_cast<unsigned long long>(g_allocations.load()),
              static_cast<unsigned long long>(g_bytes.load()));
  if (scans < 40) {
    std::fprintf(stderr, "FAIL: only %llu scans in steady state\n", static_cast<unsigned long long>(scans));
    return 1;
  }
  std::printf("EKF guesses: %llu of %llu scans; rates taken: %llu\n",
              static_cast<unsigned long long>(metrics.egomotion_ekf_guesses.get()),
              static_cast<unsigned long long>(metrics.scans_total.get()),
              static_cast<unsigned long long>(metrics.ekf_inputs[0][0].get()));
  if (metrics.egomotion_ekf_guesses.get() == 0 || metrics.ekf_inputs[0][0].get() == 0) {
    std::fprintf(stderr, "FAIL: the EKF did not run (no guess, no rates taken)\n");
    return 1;
  }
  std::printf("tracking: %llu detections, %llu tracks started\n",
              static_cast<unsigned long long>(metrics.detections.get()),
              static_cast<unsigned long long>(metrics.tracks_started.get()));
  if (metrics.detections.get() == 0 || metrics.tracks_started.get() == 0) {
    std::fprintf(stderr, "FAIL: the tracker did not run (no detections, no tracks)\n");
    return 1;
  }
  if (g_allocations.load() != 0) {
    std::fprintf(stderr, "FAIL: %llu heap allocations in steady state\n",
                 static_cast<unsigned long long>(g_allocations.load()));
    return 1;
  }
  std::printf("OK: zero heap allocations over %llu scans\n", static_cast<unsigned long long>(scans));
  if (const int r = kitti_traffic(argv[1], out / "commands-kitti.log"); r != 0) return r;
  return kitti_traffic(argv[1], "/dev/full");
}
