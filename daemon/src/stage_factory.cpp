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
#include "terraind/hal/can_bus.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/pipeline/scan_assembler.hpp"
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

/// DriveCommand frames (pipeline/vehicle) onto a CAN back-end (hal/can).
class CanCommand final : public CommandStage {
 public:
  CanCommand(std::unique_ptr<hal::CanBus> bus, std::uint32_t id, bool capture_clock)
      : bus_(std::move(bus)), id_(id), capture_clock_(capture_clock) {}
  int send(const PlanResult& cmd, std::int64_t stamp_ns, std::uint8_t* payload) override {
    vehicle::DriveCommand dc;
    dc.speed_mps = cmd.speed_mps;
    dc.steering_deg = cmd.steering_deg;
    dc.mode = cmd.mode;
    dc.alive_counter = alive_;
    hal::CanFrame f;
    f.id = id_;
    f.dlc = static_cast<std::uint8_t>(vehicle::kFrameBytes);
    // Data id of the E2E CRC: the frame's CAN id (DESIGN.md "CAN").
    (void)vehicle::encode_drive_command(dc, static_cast<std::uint16_t>(id_), f.data.data());
    // Replay stamps frames with the capture's clock; live frames take the bus's wall clock.
    f.stamp_ns = capture_clock_ ? stamp_ns : 0;
    std::copy(f.data.begin(), f.data.end(), payload);
    if (bus_->send(f) != 1) return -1;
    alive_ = static_cast<std::uint8_t>((alive_ + 1) & 0x0F);
    return static_cast<int>(vehicle::kFrameBytes);
  }

 private:
  std::unique_ptr<hal::CanBus> bus_;
  std::uint32_t id_;
  bool capture_clock_;
  std::uint8_t alive_ = 0;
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
  s.absent.emplace_back("plan (spline-template planner not in this build: every command is Stop)");
  // command
  {
    hal::CanBusOptions o;
    o.backend = opt.replay ? "log" : c.can.backend;
    o.interface = c.can.interface;
    o.log_path = opt.replay ? opt.command_log : c.can.log_path;
    o.socket_address = c.can.socket_address;
    auto bus = hal::open_can_bus(o);
    const std::string name = bus->name();
    s.command = std::make_unique<CanCommand>(std::move(bus), c.can.drive_command_id, opt.replay);
    s.present.push_back("command (DriveCommand 0x" + [&] {
      char b[16];
      std::snprintf(b, sizeof b, "%X", c.can.drive_command_id);
      return std::string(b);
    }() + " on " + name + ")");
  }
  return s;
}

}  // namespace terraind::daemon
