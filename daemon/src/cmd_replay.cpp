// terraind replay: the same Perception object as `terraind run`, fed from a pcap capture or a
// folder of KITTI-layout scans instead of the rx thread. Writes into --out:
//   grids/NNNNNN.{pgm,yaml,png}, points/NNNNNN.u8 (one per processed scan, NNNNNN = scan index:
//   the revolution's number in a capture; a scan folder's file number, so points/000104.u8
//   goes with 000104.bin and labels/000104.label),
//   commands.log (can-utils log, stamped with the capture's clock), metrics.json.
// As fast as possible by default; --realtime paces datagrams (or scans) at the capture's own
// timing. Grids, per-point labels and command payloads depend only on the input, the seed and
// the sampler's thread count (tests/unit/test_daemon_replay.cpp checks byte identity).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <iostream>
#include <numbers>
#include <span>
#include <thread>

#include <spdlog/spdlog.h>

#include "terraind/config/config.hpp"
#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/metrics_text.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/runtime.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/daemon/system.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/scan_folder_source.hpp"
#include "terraind/hal/velodyne/sensor_detect.hpp"

namespace terraind::cmd {

namespace {

namespace fs = std::filesystem;
namespace vd = hal::velodyne;

std::string scan_name(std::uint64_t index) {
  char b[16];
  std::snprintf(b, sizeof b, "%06llu", static_cast<unsigned long long>(index));
  return b;
}

/// Writes each processed scan's outputs (replay only: allocation and file I/O are fine here).
class FileWriter final : public daemon::ScanObserver {
 public:
  explicit FileWriter(fs::path out) : out_(std::move(out)) {}
  void on_scan_done(const daemon::ScanResult& r) override {
    ++scans_;
    if (r.grid == nullptr) return;
    const std::string n = scan_name(r.scan->index);
    if (r.tracker != nullptr) {
      // tracking.enabled: the moving objects into the picture and into tracks.csv
      overlay_.resize(r.grid->labels.size());
      r.tracker->overlay(r.grid->geometry, overlay_);
      files::write_grid_files(out_ / "grids" / n, *r.grid, overlay_);
      write_tracks(r.scan->index, *r.tracker);
    } else {
      files::write_grid_files(out_ / "grids" / n, *r.grid);
    }
    files::write_point_labels(out_ / "points" / (n + ".u8"),
                              std::span<const std::uint8_t>(r.point_labels, r.scan->count));
    if (r.plan != nullptr) write_plan(r.scan->index, *r.plan);
    ++written_;
  }
  [[nodiscard]] std::uint64_t written() const { return written_; }

 private:
  /// tracks.csv (docs/tracking.md "Outputs"): one line per moving track per scan, in the
  /// scan's levelled grid frame.
  void write_tracks(std::uint64_t scan, const tracking::Tracker& t) {
    if (!tracks_.is_open()) {
      tracks_.open(out_ / "tracks.csv");
      if (!tracks_) throw std::runtime_error("cannot write " + (out_ / "tracks.csv").string());
      tracks_ << "scan,track,class,x_m,y_m,yaw_deg,speed_mps,length_m,width_m,detections,scans_unseen\n";
    }
    for (const tracking::Track& k : t.tracks()) {
      if (!k.moving) continue;
      const egomotion::Pose2d p = t.current_pose(k);
      char line[256];
      std::snprintf(line, sizeof line, "%llu,%u,%s,%.3f,%.3f,%.1f,%.2f,%.2f,%.2f,%d,%d\n",
                    static_cast<unsigned long long>(scan), k.id, tracking::to_string(k.cls), p.x_m, p.y_m,
                    p.yaw_rad * 180.0 / std::numbers::pi, k.speed(), k.length_m, k.width_m, k.hits, k.misses);
      tracks_ << line;
    }
    tracks_.flush();
  }

  /// plan.csv (docs/architecture.md "Replay"): what the planner decided on each scan, before
  /// the safety monitor (commands.log holds what went to the vehicle).
  void write_plan(std::uint64_t scan, const daemon::PlanResult& p) {
    if (!plan_.is_open()) {
      plan_.open(out_ / "plan.csv");
      if (!plan_) throw std::runtime_error("cannot write " + (out_ / "plan.csv").string());
      plan_ << "scan,plan,speed_mps,steering_deg,template,admissible,moving_objects,moving_refused,unseen_refused\n";
    }
    char line[160];
    std::snprintf(line, sizeof line, "%llu,%s,%.2f,%.2f,%d,%d,%d,%d,%d\n", static_cast<unsigned long long>(scan),
                  p.ok && p.mode == vehicle::DriveMode::Drive ? "drive" : "stop", static_cast<double>(p.speed_mps),
                  static_cast<double>(p.steering_deg), p.template_index, p.admissible, p.moving_objects,
                  p.moving_refused, p.unseen_refused);
    plan_ << line;
    plan_.flush();
  }

  fs::path out_;
  std::ofstream plan_;
  std::ofstream tracks_;
  std::vector<terrain::Overlay> overlay_;
  std::uint64_t scans_ = 0;
  std::uint64_t written_ = 0;
};

void drain(RtLog& log, spdlog::logger& logger) {
  while (LogRecord* r = log.front()) {
    daemon::write_record(logger, *r);
    log.pop();
  }
}

vd::SensorModel detect_sensor(const fs::path& pcap, std::uint16_t port) {
  hal::PcapSource src({.file = pcap, .dst_port = port});
  vd::SensorDetector det;
  hal::Datagram d;
  for (int i = 0; i < 200 && src.next(d, 0) == hal::ReadStatus::Ok; ++i) {
    det.add_packet(d.bytes.data(), d.size, d.arrival_ns);
  }
  return det.result().model;
}

}  // namespace

int replay(int argc, char** argv) {
  cli::Args args(
      "replay", "Run the daemon's pipeline on a pcap capture or a folder of KITTI-layout scans.",
      {{.name = "config", .required = true, .value_name = "FILE", .help = "configuration file"},
       {.name = "pcap", .value_name = "FILE", .help = "Velodyne capture (pcap / pcapng)"},
       {.name = "scans", .value_name = "DIR", .help = "folder of NNNNNN.bin scans (KITTI layout)"},
       {.name = "realtime", .takes_value = false, .help = "pace at the capture's own timing"},
       {.name = "seed", .value_name = "N", .help = "sampler seed (default: mrf.seed)"},
       {.name = "set", .repeatable = true, .value_name = "KEY=VALUE",
        .help = "override a configuration key"},
       {.name = "out",
        .required = true,
        .value_name = "DIR",
        .help = "output folder: grids/, points/, commands.log, plan.csv, metrics.json; tracks.csv with tracking.enabled"}});
  if (!args.parse(argc, argv, 2)) return 0;
  if (args.has("pcap") == args.has("scans")) {
    throw cli::UsageError("replay: give exactly one of --pcap FILE or --scans DIR");
  }
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const auto seed = static_cast<std::uint64_t>(
      args.get_int("seed", static_cast<long long>(cfg.mrf.seed), 0, (1LL << 62)));
  const bool realtime = args.has("realtime");
  const fs::path out = args.get("out");
  fs::create_directories(out / "grids");
  fs::create_directories(out / "points");
  auto logger = daemon::make_logger(cfg.log);
  daemon::install_signal_handlers();

  daemon::StageOptions so;
  so.seed = seed;
  so.replay = true;
  so.command_log = out / "commands.log";
  so.points_input = args.has("scans");
  if (args.has("pcap") && cfg.lidar.sensor == "auto") {
    so.detected_model = detect_sensor(args.get("pcap"), cfg.lidar.port);
  }
  // The lidar's own GPS (egomotion.lidar_gps): the capture's position packets.
  const bool lidar_gps = cfg.egomotion.lidar_gps && cfg.egomotion.source == "icp" && args.has("pcap");
  std::unique_ptr<daemon::NavRing> perception_nav_ring;
  if (lidar_gps) {
    perception_nav_ring = std::make_unique<daemon::NavRing>(static_cast<std::size_t>(cfg.egomotion.ring_slots));
    so.nav_rings.push_back(perception_nav_ring.get());
  }
  daemon::Stages stages = daemon::make_stages(cfg, so);
  daemon::log_stages(*logger, stages);

  PipelineMetrics metrics;
  RtLog log(static_cast<std::size_t>(cfg.log.ring_slots), daemon::rt_level(cfg.log.level));
  FileWriter writer(out);
  daemon::Perception perception(cfg, std::move(stages), metrics, log, nullptr, &writer,
                                /*capture_clock=*/true);
  if (perception_nav_ring) perception.set_nav_ring(*perception_nav_ring, cfg);

  std::string source_note;
  const auto t_start = std::chrono::steady_clock::now();
  if (args.has("pcap")) {
    hal::PcapSource src({.file = args.get("pcap"), .dst_port = cfg.lidar.port,
                         .also_port = lidar_gps ? cfg.lidar.position_port : std::uint16_t{0}});
    hal::Datagram d;
    std::int64_t first_capture_ns = -1;
    hal::ReadStatus st = hal::ReadStatus::Ok;
    while (daemon::g_stop_signal.load() == 0 && (st = src.next(d, 0)) == hal::ReadStatus::Ok) {
      if (realtime) {
        if (first_capture_ns < 0) first_capture_ns = d.arrival_ns;
        std::this_thread::sleep_until(t_start + std::chrono::nanoseconds(d.arrival_ns - first_capture_ns));
      }
      metrics.packets_received.add();
      perception.on_packet(d, monotonic_ns(), 0);
      drain(log, *logger);
    }
    if (st == hal::ReadStatus::Error) throw std::runtime_error(src.error());
    if (!src.warning().empty()) {
      logger->warn("{}", src.warning());
      source_note = src.warning();
    }
    const auto& s = src.stats();
    logger->info("capture: {} datagrams to port {}, {} filtered (other ports), {} not UDP, "
                 "{} malformed, {} truncated records",
                 s.datagrams, cfg.lidar.port, s.filtered, s.non_udp, s.malformed,
                 s.truncated_records);
  } else {
    hal::ScanFolderSource src({.path = args.get("scans")});
    const double period_s = 60.0 / cfg.lidar.rpm;
    std::vector<Point> pts;
    pts.reserve(src.max_points());
    // Outputs are named by the scans' own numbers when every file has one and they rise with
    // the name order (distinct); otherwise by position in the folder.
    bool by_number = true;
    for (std::size_t i = 0; i < src.size(); ++i) {
      by_number = by_number && src.info(i).number >= 0 && (i == 0 || src.info(i).number > src.info(i - 1).number);
    }
    if (!by_number) logger->info("scan folder: outputs named by position (not every scan file is numbered in order)");
    for (std::size_t i = 0; i < src.size() && daemon::g_stop_signal.load() == 0; ++i) {
      if (src.read(i, pts) != hal::ScanReadStatus::Ok) throw std::runtime_error(src.error());
      // The folder's clock: times.txt when it has one, else the index times the scan period.
      const std::int64_t stamp_ns =
          src.info(i).has_stamp ? src.info(i).stamp_ns
                                : static_cast<std::int64_t>(static_cast<double>(i) * period_s * 1e9);
      if (realtime) std::this_thread::sleep_until(t_start + std::chrono::nanoseconds(stamp_ns));
      const std::uint64_t index = by_number ? static_cast<std::uint64_t>(src.info(i).number) : i;
      daemon::ScanView v{pts.data(), pts.size(), index, stamp_ns, false};
      perception.on_scan(v, monotonic_ns());
      drain(log, *logger);
    }
    logger->info("scan folder {}: {} scans, {} points{}", src.scan_dir().string(), src.stats().scans,
                 src.stats().points, src.has_times() ? ", times.txt" : "");
  }
  perception.finish(monotonic_ns());
  perception.shutdown(monotonic_ns());
  drain(log, *logger);

  {
    std::ofstream mj(out / "metrics.json", std::ios::binary | std::ios::trunc);
    mj << daemon::metrics_json(metrics, {}, perception.stages());
    if (!mj) throw std::runtime_error((out / "metrics.json").string() + ": cannot write");
  }
  const StageStats& e2e = metrics.stage(Stage::EndToEnd);
  std::cout << "replay: " << metrics.packets_received.get() << " packets, "
            << metrics.packets_decoded.get() << " decoded, "
            << (lidar_gps ? std::to_string(metrics.packets_position.get()) + " position, " : std::string())
            << metrics.dropped_total()
            << " dropped; " << metrics.scans_total.get() << " scans, " << writer.written()
            << " grids written, " << metrics.commands_total.get() << " commands; CPU per scan p99 "
            << static_cast<double>(e2e.cpu.quantile_ns(0.99)) * 1e-6 << " ms; outputs in "
            << out.string() << "\n";
  if (!source_note.empty()) std::cout << "replay: note: " << source_note << "\n";
  logger->flush();
  spdlog::shutdown();
  return 0;
}

}  // namespace terraind::cmd
