// Builds the stages this build has (see stages.hpp): adapters from the capability areas' code
// to the pipeline's stage interfaces. A capability that has not landed is reported as absent
// with the reason; the pipeline runs without it and says so.
#include "terraind/daemon/stage_factory.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <span>
#include <stdexcept>

#include "terraind/config/model_file.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/daemon/vehicle_setup.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/pipeline/scan_assembler.hpp"
#include "terraind/pipeline/stage_metrics.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::daemon {

namespace vd = hal::velodyne;

namespace {

/// Velodyne decoder (hal/velodyne) + scan assembler (pipeline): datagrams -> revolutions.
class VelodyneFrontEnd final : public LidarFrontEnd {
 public:
  VelodyneFrontEnd(vd::SensorModel model, const vd::Calibration& cal, const config::Config& c)
      : decoder_(model, cal, decoder_config(c)),
        assembler_(assembler_config(c)),
        scan_(assembler_.make_scan()),
        packet_(std::make_unique<DecodedPacket>()) {}

  PacketResult decode(const hal::Datagram& d) override {
    // Position packets (512 bytes, port 8308) and anything else that is not a data packet.
    if (d.size != vd::kDataPacketBytes) return PacketResult::NotLidar;
    const vd::DecodeStatus s = decoder_.decode(d.bytes.data(), d.size, d.arrival_ns, *packet_);
    if (s != vd::DecodeStatus::Ok) return PacketResult::Malformed;
    current_arrival_ns_ = d.arrival_ns;
    return PacketResult::Decoded;
  }
  bool assemble() override {
    const bool done = assembler_.add(*packet_, scan_);
    if (done) scan_stamp_ns_ = current_arrival_ns_;
    return done;
  }
  bool flush() override {
    const bool done = assembler_.flush(scan_);
    if (done) scan_stamp_ns_ = current_arrival_ns_;
    return done;
  }
  [[nodiscard]] ScanView scan() const override {
    return ScanView{scan_.points.data(), scan_.points.size(), scan_.index, scan_stamp_ns_,
                    scan_.partial()};
  }

 private:
  static vd::DecoderConfig decoder_config(const config::Config& c) {
    vd::DecoderConfig d;
    d.min_range_m = c.lidar.min_range_m;
    d.max_range_m = c.lidar.max_range_m;
    return d;
  }
  static ScanAssemblerConfig assembler_config(const config::Config& c) {
    ScanAssemblerConfig a;
    a.cut_angle_deg = c.lidar.cut_angle_deg;
    return a;
  }
  vd::PacketDecoder decoder_;
  ScanAssembler assembler_;
  Scan scan_;
  std::unique_ptr<DecodedPacket> packet_;  // 12 kB: on the heap, once
  std::int64_t current_arrival_ns_ = 0;
  std::int64_t scan_stamp_ns_ = 0;
};

/// Terrain classifier (pipeline/terrain): grid, features, MRF, per-point labels.
class TerrainAdapter final : public TerrainStage {
 public:
  TerrainAdapter(const terrain::ClassifierConfig& k, const terrain::Model& m) : c_(k, m) {}
  void classify(const ScanView& scan, LabelGrid& grid, std::uint8_t* point_labels) override {
    (void)c_.classify(std::span<const Point>(scan.points, scan.count),
                      std::span<std::uint8_t>(point_labels, scan.count));
    // Same geometry, same size: a copy, no allocation.
    std::copy(c_.grid().labels.begin(), c_.grid().labels.end(), grid.labels.begin());
  }
  [[nodiscard]] GridGeometry geometry() const override { return c_.config().geometry; }

 private:
  terrain::TerrainClassifier c_;
};

/// Spline-template planner (pipeline/planner, thesis 4.7) over the classified grid.
class PlannerAdapter final : public PlannerStage {
 public:
  PlannerAdapter(const config::Config& c, const GridGeometry& g) : runner_(c, g) {}
  void plan(const LabelGrid& grid, const ScanView& /*scan*/, PlanResult& out) override {
    const planner::PlanResult& r = runner_.plan(grid);
    out.speed_mps = static_cast<float>(r.speed_mps);
    out.steering_deg = static_cast<float>(r.steering_deg);
    out.mode = r.mode;
    out.template_index = r.template_index;
  }

 private:
  setup::PlannerRunner runner_;
};

/// DriveCommand + Status frames through the safety controller (pipeline/vehicle) onto a CAN
/// back-end (hal/can), with the e-stop / system-OK lines (hal/gpio). Live, the safety clock is
/// CLOCK_MONOTONIC and the scan's stamp is its last packet's arrival (the deadline's start);
/// in replay both are the capture's clock and frames carry it.
class SafeCommand final : public CommandStage {
 public:
  SafeCommand(const config::Config& c, const StageOptions& opt)
      : link_(c, opt.replay ? "log" : std::string(), opt.replay ? opt.command_log : std::filesystem::path()),
        replay_(opt.replay) {}
  int send(const PlanResult& cmd, std::int64_t stamp_ns, std::uint8_t* payload) override {
    vehicle::PlanCommand pc;
    pc.ok = cmd.mode == vehicle::DriveMode::Drive;
    pc.speed_mps = cmd.speed_mps;
    pc.steering_deg = cmd.steering_deg;
    pc.template_index = cmd.template_index;
    const std::uint64_t failures = link_.link().stats().send_failures;
    const std::int64_t now = replay_ ? stamp_ns : monotonic_ns();
    const vehicle::ControllerOutput& out =
        link_.send(now, replay_ ? std::max<std::int64_t>(stamp_ns, 1) : 0, replay_ ? now : stamp_ns, now, pc);
    std::copy(out.drive_bytes.begin(), out.drive_bytes.end(), payload);
    return link_.link().stats().send_failures == failures ? static_cast<int>(vehicle::kFrameBytes) : -1;
  }
  int idle(std::int64_t now_mono_ns) override {
    if (replay_) return 0;
    return link_.idle(now_mono_ns) ? 1 : 0;
  }

 private:
  setup::CommandLink link_;
  bool replay_;
};

vd::SensorModel pick_model(const config::Config& c, const StageOptions& opt,
                           std::size_t calibration_lasers) {
  if (c.lidar.sensor != "auto") return *vd::parse_sensor_model(c.lidar.sensor);
  if (opt.detected_model != vd::SensorModel::Unknown) return opt.detected_model;
  switch (calibration_lasers) {
    case 64: return vd::SensorModel::Hdl64e;
    case 32: return vd::SensorModel::Hdl32e;
    case 16: return vd::SensorModel::Vlp16;
    default: break;
  }
  throw std::runtime_error(
      "lidar.sensor is 'auto' and neither the calibration (" + std::to_string(calibration_lasers) +
      " lasers) nor the packets tell the sensor: set lidar.sensor to hdl64e, hdl32e or vlp16");
}

}  // namespace

Stages make_stages(const config::Config& c, const StageOptions& opt) {
  Stages s;
  // decode + assemble
  {
    vd::Calibration cal;
    vd::SensorModel model = vd::SensorModel::Unknown;
    if (!c.lidar.calibration.empty()) {
      const vd::Calibration probe = vd::load_calibration(c.lidar.calibration);
      model = pick_model(c, opt, vd::real_laser_count(probe));
      cal = vd::load_calibration(c.lidar.calibration, model);
    } else {
      model = pick_model(c, opt, 0);
      cal = vd::default_calibration(model);
    }
    s.front_end = std::make_unique<VelodyneFrontEnd>(model, cal, c);
    s.present.push_back("decode (Velodyne " + std::string(vd::to_string(model)) + ", " +
                        (c.lidar.calibration.empty() ? std::string("factory angles")
                                                     : c.lidar.calibration.filename().string()) +
                        ")");
    s.present.emplace_back("assemble (revolutions cut at " + std::to_string(c.lidar.cut_angle_deg) +
                           " deg)");
  }
  // classify
  if (c.model.path.empty()) {
    s.absent.emplace_back("classify (model.path not set: no trained feature model)");
  } else {
    terrain::ClassifierConfig k = setup::classifier_config(c);
    k.seed = opt.seed;
    const terrain::Model m = config::load_model_file(c.model.path);
    s.terrain = std::make_unique<TerrainAdapter>(k, m);
    s.present.push_back("classify (model " + c.model.path.filename().string() + ")");
  }
  if (s.terrain) {
    s.planner = std::make_unique<PlannerAdapter>(c, s.terrain->geometry());
    s.present.push_back("plan (spline templates, goal " + c.planner.goal + ")");
  } else {
    s.absent.emplace_back("plan (no classified grid to plan on: every command is Stop)");
  }
  // command
  {
    auto cmd = std::make_unique<SafeCommand>(c, opt);
    std::string name = opt.replay ? "log:" + opt.command_log.string() : c.can.backend;
    char b[64];
    std::snprintf(b, sizeof b, "command (DriveCommand 0x%X, Status 0x%X on ", c.can.drive_command_id,
                  c.can.status_id);
    s.command = std::move(cmd);
    s.present.push_back(std::string(b) + name + ", gpio " + c.gpio.backend + ")");
  }
  return s;
}

}  // namespace terraind::daemon
