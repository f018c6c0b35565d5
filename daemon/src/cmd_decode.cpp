// terraind decode --pcap FILE --calibration FILE [--sensor hdl64e|hdl32e|vlp16] --out DIR
// Decodes a Velodyne capture into one KITTI-layout frame file per revolution
// (DESIGN.md "Decoded frames"): frame_NNNNNN.bin with float32 x, y, z, intensity per point,
// REP-103 sensor frame, intensity 0-255, ring-major (laser after laser) as KITTI's files.
// The first and last revolutions are written even when partial and marked so in the summary;
// then the drop counters by reason.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <vector>

#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"
#include "terraind/hal/velodyne/sensor_detect.hpp"
#include "terraind/pipeline/scan_assembler.hpp"

namespace terraind::cmd {

namespace {

namespace vd = terraind::hal::velodyne;

constexpr std::uint16_t kDataPort = 2368;
constexpr std::size_t kDetectPackets = 400;  // ~0.2 s of HDL-32E data, 0.5 s of VLP-16

static_assert(std::endian::native == std::endian::little,
              "frame files are little-endian float32 (KITTI layout)");

// Ring-major, as KITTI's own files: laser after laser (by index), each laser's returns in
// firing order from azimuth 0 round to 360 deg. A laser's rotational correction moves its
// first or last returns across 0 (a revolution is cut at block azimuths): the run is turned
// to start where its azimuth wraps, so it goes round once and stays in spatial order. The
// files carry no laser index: this order is what lets `classify` find the scan lines
// (stride 1) and rings that `replay` takes from the decoded points' laser indices.
void write_frame(const std::filesystem::path& dir, const Scan& scan, std::vector<float>& buf,
                 std::vector<std::uint32_t>& order) {
  const auto& pts = scan.points;
  order.assign(pts.size(), 0);
  std::array<std::size_t, 257> start{};  // counting sort by laser: start[l] = first slot of laser l
  for (const Point& p : pts) ++start[static_cast<std::size_t>(p.laser) + 1];
  for (std::size_t l = 1; l < start.size(); ++l) start[l] += start[l - 1];
  std::array<std::size_t, 257> next = start;
  for (std::size_t i = 0; i < pts.size(); ++i) order[next[pts[i].laser]++] = static_cast<std::uint32_t>(i);
  for (std::size_t l = 0; l + 1 < start.size(); ++l) {
    const auto b = order.begin() + static_cast<std::ptrdiff_t>(start[l]);
    const auto e = order.begin() + static_cast<std::ptrdiff_t>(start[l + 1]);
    for (auto k = b; k != e && k + 1 != e; ++k) {
      if (pts[*(k + 1)].azimuth_cdeg + 18000 < pts[*k].azimuth_cdeg) {  // wraps past 0
        std::rotate(b, k + 1, e);
        break;
      }
    }
  }
  buf.resize(pts.size() * 4);
  for (std::size_t j = 0; j < order.size(); ++j) {
    const Point& p = pts[order[j]];
    buf[4 * j] = p.x_m;
    buf[4 * j + 1] = p.y_m;
    buf[4 * j + 2] = p.z_m;
    buf[4 * j + 3] = p.intensity;
  }
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06llu.bin", static_cast<unsigned long long>(scan.index));
  const auto path = dir / name;
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(buf.data()),
          static_cast<std::streamsize>(buf.size() * sizeof(float)));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

vd::SensorModel detect(const std::filesystem::path& pcap, std::size_t calibration_lasers) {
  hal::PcapSource src({.file = pcap, .dst_port = kDataPort});
  vd::SensorDetector det;
  det.set_calibration_lasers(calibration_lasers);
  auto d = std::make_unique<hal::Datagram>();
  while (det.packets() < kDetectPackets && src.next(*d, 0) == hal::ReadStatus::Ok) {
    det.add_packet(d->bytes.data(), d->size, d->arrival_ns);
  }
  const vd::DetectResult r = det.result();
  if (r.model == vd::SensorModel::Unknown) {
    throw cli::UsageError("cannot tell which sensor recorded " + pcap.string() + " (" + r.reason +
                          "); give --sensor hdl64e|hdl32e|vlp16");
  }
  std::cout << "sensor: " << vd::to_string(r.model) << " (" << r.reason << ")\n";
  return r.model;
}

}  // namespace

int decode(int argc, char** argv) {
  cli::Args args("decode",
                 "Decode a Velodyne pcap/pcapng capture into KITTI-layout frame files, one per "
                 "revolution (frame_NNNNNN.bin in --out).",
                 {{.name = "pcap", .required = true, .value_name = "FILE",
                   .help = "capture with the sensor's data packets (UDP port 2368)"},
                  {.name = "calibration", .required = true, .value_name = "FILE",
                   .help = "the sensor's calibration: Velodyne db.xml or ROS velodyne yaml"},
                  {.name = "sensor", .value_name = "MODEL",
                   .help = "hdl64e | hdl32e | vlp16 (default: recognised from the data)"},
                  {.name = "out", .required = true, .value_name = "DIR",
                   .help = "folder for the frame files (created if missing)"}});
  if (!args.parse(argc, argv, 2)) return 0;

  const std::filesystem::path pcap = args.get("pcap");
  const std::filesystem::path cal_file = args.get("calibration");
  const std::filesystem::path out_dir = args.get("out");

  vd::SensorModel model = vd::SensorModel::Unknown;
  if (auto s = args.opt("sensor")) {
    const auto m = vd::parse_sensor_model(*s);
    if (!m) throw cli::UsageError("--sensor: '" + *s + "' is not one of hdl64e, hdl32e, vlp16");
    model = *m;
  }
  if (model == vd::SensorModel::Unknown) {
    const vd::Calibration probe = vd::load_calibration(cal_file);
    model = detect(pcap, probe.size());
  }
  const vd::Calibration cal = vd::load_calibration(cal_file, model);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir)) {
    throw std::runtime_error("--out: cannot create folder " + out_dir.string());
  }

  hal::PcapSource src({.file = pcap, .dst_port = kDataPort});
  vd::PacketDecoder decoder(model, cal);
  ScanAssembler assembler;
  Scan scan = assembler.make_scan();
  auto datagram = std::make_unique<hal::Datagram>();
  auto packet = std::make_unique<DecodedPacket>();
  std::vector<float> buf;
  std::vector<std::uint32_t> order;
  buf.reserve(4 * 300'000);

  std::size_t frames = 0, partial = 0;
  auto emit = [&](const Scan& s) {
    write_frame(out_dir, s, buf, order);
    ++frames;
    if (s.partial()) ++partial;
    std::printf("frame %06llu  points %7zu  time_span_s %.6f  %s%s\n",
                static_cast<unsigned long long>(s.index), s.points.size(), s.time_span_s(),
                s.partial() ? "partial" : "full",
                s.lost_packets > 0 ? ("  lost_packets " + std::to_string(s.lost_packets)).c_str()
                                   : "");
  };

  hal::ReadStatus st = hal::ReadStatus::Ok;
  while ((st = src.next(*datagram, 0)) == hal::ReadStatus::Ok) {
    if (decoder.decode(datagram->bytes.data(), datagram->size, datagram->arrival_ns, *packet) !=
        vd::DecodeStatus::Ok) {
      continue;  // counted by the decoder
    }
    if (assembler.add(*packet, scan)) emit(scan);
  }
  if (assembler.flush(scan)) emit(scan);

  const auto& ds = decoder.stats();
  const auto& ss = src.stats();
  const auto& as = assembler.stats();
  std::printf("sensor %s  return_mode %s  frames %zu (full %zu, partial %zu)  points %llu\n",
              std::string(vd::to_string(model)).c_str(),
              std::string(vd::to_string(decoder.last_return_mode())).c_str(), frames,
              frames - partial, partial, static_cast<unsigned long long>(ds.points));
  std::printf(
      "packets: datagrams %llu  decoded %llu  bad_gps_time %llu\n"
      "dropped datagrams: short %llu  long %llu  no_valid_block %llu  late_or_duplicate %llu  "
      "oversized %llu  malformed %llu  non_udp %llu  ip_fragments %llu  snapped_records %llu  "
      "truncated_records %llu\n"
      "dropped blocks: bad_block_id %llu  bad_azimuth %llu\n"
      "dropped returns: zero_distance %llu  out_of_range %llu  overflow %llu  "
      "dual_duplicates %llu\n"
      "estimated lost packets: %llu  azimuth resyncs: %llu  other ports skipped: %llu\n",
      static_cast<unsigned long long>(ss.datagrams), static_cast<unsigned long long>(ds.decoded),
      static_cast<unsigned long long>(ds.bad_gps_time),
      static_cast<unsigned long long>(ds.short_datagrams),
      static_cast<unsigned long long>(ds.long_datagrams),
      static_cast<unsigned long long>(ds.no_valid_block),
      static_cast<unsigned long long>(as.late_or_duplicate),
      static_cast<unsigned long long>(ss.oversized), static_cast<unsigned long long>(ss.malformed),
      static_cast<unsigned long long>(ss.non_udp), static_cast<unsigned long long>(ss.ip_fragments),
      static_cast<unsigned long long>(ss.snapped_records),
      static_cast<unsigned long long>(ss.truncated_records),
      static_cast<unsigned long long>(ds.bad_block_id),
      static_cast<unsigned long long>(ds.bad_azimuth),
      static_cast<unsigned long long>(ds.zero_distance),
      static_cast<unsigned long long>(ds.out_of_range),
      static_cast<unsigned long long>(as.overflow_points),
      static_cast<unsigned long long>(ds.dual_duplicates),
      static_cast<unsigned long long>(as.lost_packets),
      static_cast<unsigned long long>(as.azimuth_resyncs),
      static_cast<unsigned long long>(ss.filtered));
  if (!src.warning().empty()) std::printf("warning: %s\n", src.warning().c_str());
  std::fflush(stdout);
  if (st == hal::ReadStatus::Error) {
    std::cerr << "terraind decode: " << src.error() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace terraind::cmd
