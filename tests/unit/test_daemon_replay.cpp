// terraind replay: the outputs DESIGN.md lists, byte-identical across runs for the same input,
// seed and thread count; a different seed changes the grids; counters add up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

#include "daemon_test_util.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/pcap_writer.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"

namespace t = terraind::test;
namespace fs = std::filesystem;
namespace vd = terraind::hal::velodyne;

namespace {

using t::slurp;

int replay(const fs::path& out, const fs::path& model, const std::string& seed,
           const std::string& input_flag, const fs::path& input, const std::string& config) {
  const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                          (t::source_dir() / "config/examples" / config).string() + " " +
                          input_flag + " " + input.string() + " --seed " + seed +
                          " --set model.path=" + model.string() + " --out " + out.string() +
                          " > " + (out.string() + ".log") + " 2>&1";
  return std::system(cmd.c_str());
}

/// The DriveCommand lines (id 100) of a can-utils log. The Status frames (id 101) beside them
/// carry measured times (plan_time_ms), so they are not part of the byte-identity promise.
std::string drive_lines(const std::string& log) {
  std::istringstream in(log);
  std::string line, out;
  while (std::getline(in, line)) {
    if (line.find(" 100#") != std::string::npos) out += line + "\n";
  }
  return out;
}

/// Every output file under `dir`, relative path -> bytes; metrics.json (timings) left out and
/// commands.log reduced to its DriveCommand lines.
std::map<std::string, std::string> outputs(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().filename() == "metrics.json") continue;
    std::string bytes = slurp(e.path());
    if (e.path().filename() == "commands.log") bytes = drive_lines(bytes);
    m[fs::relative(e.path(), dir).string()] = bytes;
  }
  return m;
}

}  // namespace

TEST(DaemonReplay, PcapOutputsAreCompleteAndByteIdentical) {
  const t::TempDir tmp("replay");
  const auto& dir = tmp.path();
  // The model hdl32e.yaml ships with (geometry only): the KITTI model's intensity features read
  // this sensor's 0-255 intensities as far outside every label, and its labels freeze.
  const auto model = t::source_dir() / "config/models/hdl64e-semantickitti-geometry.yaml";
  const auto pcap = t::data("velodyne/pcap/hdl32e-monterey.pcap");
  ASSERT_EQ(replay(dir / "a", model, "7", "--pcap", pcap, "hdl32e.yaml"), 0);
  ASSERT_EQ(replay(dir / "b", model, "7", "--pcap", pcap, "hdl32e.yaml"), 0);
  ASSERT_EQ(replay(dir / "c", model, "8", "--pcap", pcap, "hdl32e.yaml"), 0);

  const auto a = outputs(dir / "a");
  // 17 full + 2 partial revolutions (PROVENANCE.md): every one gives a grid and point labels.
  for (int i = 0; i < 19; ++i) {
    char n[8];
    std::snprintf(n, sizeof n, "%06d", i);
    for (const char* ext : {".pgm", ".yaml", ".png"}) {
      EXPECT_EQ(a.count(std::string("grids/") + n + ext), 1U) << n << ext;
    }
    ASSERT_EQ(a.count(std::string("points/") + n + ".u8"), 1U) << n;
    for (char c : a.at(std::string("points/") + n + ".u8")) {
      ASSERT_LE(static_cast<unsigned char>(c), 3);
    }
  }
  EXPECT_EQ(a.count("grids/000019.pgm"), 0U);
  ASSERT_EQ(a.count("commands.log"), 1U);
  const std::string& log = a.at("commands.log");
  // One DriveCommand per scan, plus the stop frame on shutdown.
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 20);
  // Stamped with the capture's clock (December 2012), not today's.
  EXPECT_EQ(log.rfind("(13552", 0), 0U) << log.substr(0, 60);
  // plan.csv: the header, then what the planner decided on each of the 19 scans
  ASSERT_EQ(a.count("plan.csv"), 1U);
  const std::string& plan = a.at("plan.csv");
  EXPECT_EQ(std::count(plan.begin(), plan.end(), '\n'), 20);
  EXPECT_EQ(plan.rfind("scan,plan,speed_mps,steering_deg,template,admissible,moving_objects,moving_refused,unseen_refused\n0,", 0), 0U)
      << plan.substr(0, 120);

  // A clean capture replays without a warning. The last, partial revolution covers too little
  // of the turn to register against a whole one: its lost egomotion is said at info level.
  const std::string run_log = slurp(dir.string() + "/a.log");
  EXPECT_EQ(run_log.find(" warning "), std::string::npos) << run_log;
  EXPECT_EQ(run_log.find(" error "), std::string::npos) << run_log;
  EXPECT_NE(run_log.find(" info scan 18 (a partial revolution): egomotion lost"), std::string::npos) << run_log;

  EXPECT_EQ(a, outputs(dir / "b"));  // same input, seed, threads: byte-identical
  const auto c = outputs(dir / "c");
  bool grids_differ = false;
  for (const auto& [k, v] : a) {
    if (k.rfind("grids/", 0) == 0 && c.at(k) != v) grids_differ = true;
  }
  EXPECT_TRUE(grids_differ) << "--seed has no effect on the sampler";

  const std::string mj = slurp(dir / "a" / "metrics.json");
  EXPECT_NE(mj.find("\"packets_received\": 2702"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"packets_decoded\": 2702"), std::string::npos);
  EXPECT_NE(mj.find("\"scans_total\": 19"), std::string::npos);
  EXPECT_NE(mj.find("\"stages\": {\"present\": [\"decode"), std::string::npos);  // names the stages
}

// The real HDL-32E capture edited the two ways a stream goes wrong in its order: the network
// repeats three packets (late: dropped and counted), and the sensor restarts mid-turn, its
// azimuth a quarter turn back (packets from earlier in the capture follow, at later arrival
// times). The assembler drops seven of the restarted stream as late, then follows it; every
// datagram is counted once, decoded or dropped by reason, and the restart is reported. Inside
// the packets: five blocks get a wrong id and three an azimuth over 36000, and the range is
// cut at 30 m; the blocks and returns the decoder drops are reported as it counts them.
TEST(DaemonReplay, RepeatedPacketsAndASensorRestartAreCountedAndFollowed) {
  const t::TempDir tmp("replay_restart");
  const auto& dir = tmp.path();
  struct Packet {
    std::vector<std::uint8_t> bytes;
    std::int64_t arrival_ns;
  };
  std::vector<Packet> in;
  {
    terraind::hal::PcapSource src({t::data("velodyne/pcap/hdl32e-monterey.pcap"), 2368, 0});
    terraind::hal::Datagram d;
    while (src.next(d, 0) == terraind::hal::ReadStatus::Ok) {
      in.push_back({std::vector<std::uint8_t>(d.bytes.begin(), d.bytes.begin() + static_cast<long>(d.size)), d.arrival_ns});
    }
  }
  ASSERT_EQ(in.size(), 2702U);
  auto azimuth = [&](std::size_t i) { return static_cast<int>(in[i].bytes[2] | (in[i].bytes[3] << 8)); };
  // the restart: the earliest packet 80-100 degrees behind packet 1499
  std::size_t restart = 0;
  for (std::size_t j = 100; j < 1400 && restart == 0; ++j) {
    const int behind = ((azimuth(1499) - azimuth(j)) % 36000 + 36000) % 36000;
    if (behind >= 8000 && behind <= 10000) restart = j;
  }
  ASSERT_GT(restart, 0U);
  for (std::size_t k = 0; k < 5; ++k) in[200 + 37 * k].bytes[100 * (k + 1) + 1] = 0x42;  // id 0x42FF
  for (std::size_t k = 0; k < 3; ++k) {  // azimuth 36500 in block 3 (little-endian 0x8E94)
    in[700 + 51 * k].bytes[300 + 2] = 0x94;
    in[700 + 51 * k].bytes[300 + 3] = 0x8E;
  }
  for (std::size_t k = 0; k < 4; ++k) {  // GPS time 0xFFFFFFFF us, beyond the hour
    std::fill_n(in[400 + 60 * k].bytes.begin() + 1200, 4, std::uint8_t{0xFF});
  }
  const auto pcap = dir / "restart.pcap";
  std::size_t written = 0;
  {
    terraind::hal::PcapWriter w(pcap);
    terraind::hal::Datagram d;
    d.src_ip = 0xC0A8010A;  // 192.168.1.10 -> broadcast, as the sensor sends
    d.dst_ip = 0xFFFFFFFF;
    d.src_port = 2368;
    d.dst_port = 2368;
    std::int64_t last_ns = 0;
    auto put = [&](std::size_t i, std::int64_t at_ns) {
      std::copy(in[i].bytes.begin(), in[i].bytes.end(), d.bytes.begin());
      d.size = in[i].bytes.size();
      d.arrival_ns = at_ns;
      last_ns = at_ns;
      ASSERT_TRUE(w.write(d)) << w.error();
      ++written;
    };
    for (std::size_t i = 0; i < 1000; ++i) put(i, in[i].arrival_ns);
    for (int k = 0; k < 3; ++k) put(990 + static_cast<std::size_t>(k), last_ns + 1000);  // repeated
    for (std::size_t i = 1000; i < 1500; ++i) put(i, in[i].arrival_ns);
    const std::int64_t shift = last_ns + 553'000 - in[restart].arrival_ns;  // one packet period on
    for (std::size_t i = restart; i < restart + 700; ++i) put(i, in[i].arrival_ns + shift);
    ASSERT_TRUE(w.close()) << w.error();
  }
  ASSERT_EQ(written, 2203U);
  // What the decoder drops, counted by one of its own over the edited capture (the range the
  // replay below is given).
  vd::DecoderConfig dc;
  dc.min_range_m = 0.9;
  dc.max_range_m = 30.0;
  vd::PacketDecoder dec(vd::SensorModel::Hdl32e, vd::load_calibration(t::data("velodyne/calibration/32db.yaml")), dc);
  {
    terraind::hal::PcapSource src({pcap, 2368, 0});
    terraind::hal::Datagram d;
    auto pkt = std::make_unique<terraind::DecodedPacket>();
    while (src.next(d, 0) == terraind::hal::ReadStatus::Ok) (void)dec.decode(d.bytes.data(), d.size, d.arrival_ns, *pkt);
  }
  // (an edited packet can be written twice: in the stretch the restart repeats)
  ASSERT_GE(dec.stats().bad_block_id, 5U);
  ASSERT_GE(dec.stats().bad_azimuth, 3U);
  ASSERT_GT(dec.stats().out_of_range, 1000U);
  ASSERT_GE(dec.stats().bad_gps_time, 4U);
  const auto model = t::source_dir() / "config/models/hdl64e-semantickitti-geometry.yaml";
  ASSERT_EQ(replay(dir / "a", model, "1", "--pcap", pcap, "hdl32e.yaml --set lidar.min_range_m=0.9 --set lidar.max_range_m=30"), 0)
      << slurp(dir.string() + "/a.log");
  const std::string mj = slurp(dir / "a" / "metrics.json");
  EXPECT_NE(mj.find("\"packets_received\": 2203,"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"packets_decoded\": 2193,"), std::string::npos) << mj;  // 2203 - 3 - 7
  EXPECT_NE(mj.find("\"late_or_duplicate\": 10"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"azimuth_resyncs\": 1,"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"packets_lost\": 0,"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"blocks_dropped\": {\"bad_block_id\": " + std::to_string(dec.stats().bad_block_id) +
                    ", \"bad_azimuth\": " + std::to_string(dec.stats().bad_azimuth) + "}"),
            std::string::npos)
      << mj;
  EXPECT_NE(mj.find("\"returns_out_of_range\": " + std::to_string(dec.stats().out_of_range) + ","), std::string::npos)
      << mj;
  EXPECT_NE(mj.find("\"packets_bad_gps_time\": " + std::to_string(dec.stats().bad_gps_time) + ","),
            std::string::npos)
      << mj;
  // The same counts from terraind decode, without the rest of the pipeline.
  const std::string cmd = std::string(TERRAIND_BINARY) + " decode --pcap " + pcap.string() +
                          " --calibration " + t::data("velodyne/calibration/32db.yaml").string() +
                          " --out " + (dir / "frames").string() + " > " + (dir / "decode.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir / "decode.log");
  const std::string dl = slurp(dir / "decode.log");
  EXPECT_NE(dl.find("late_or_duplicate 10 "), std::string::npos) << dl;
  EXPECT_NE(dl.find("azimuth resyncs: 1 "), std::string::npos) << dl;
  EXPECT_NE(dl.find("bad_gps_time " + std::to_string(dec.stats().bad_gps_time) + "\n"), std::string::npos) << dl;
  // The packets without a valid time stay on the sensor's clock: no revolution spans more
  // than its tenth of a second (the capture's clock lies decades from the sensor's hour).
  std::size_t frames = 0;
  for (std::size_t at = dl.find("time_span_s "); at != std::string::npos; at = dl.find("time_span_s ", at + 1)) {
    ++frames;
    EXPECT_LT(std::stod(dl.substr(at + 12, 16)), 0.11) << dl.substr(at > 40 ? at - 40 : 0, 80);
  }
  EXPECT_GE(frames, 15U);
}

// vlp16.yaml on the VLP-16 capture (PROVENANCE.md: 50 full + 2 partial revolutions, indoors)
// through the whole pipeline with the VLP-16 model: a grid and point labels per revolution, a
// command per scan. The sensor stands among walls 1-2 m away: every full revolution's grid
// holds them next to the sensor as Obstacle, and no template is admissible, so the planner
// stops.
TEST(DaemonReplay, Vlp16CaptureRunsThroughTheWholePipeline) {
  const t::TempDir tmp("replay-vlp16");
  const auto& dir = tmp.path();
  const auto model = t::source_dir() / "config/models/vlp16-semantickitti-thinned.yaml";
  const auto pcap = t::data("velodyne/pcap/vlp16-90deg.pcap");
  ASSERT_EQ(replay(dir / "a", model, "1", "--pcap", pcap, "vlp16.yaml"), 0) << slurp(dir.string() + "/a.log");
  const std::string log = slurp(dir.string() + "/a.log");
  EXPECT_NE(log.find("decode (Velodyne vlp16, VLP16db.yaml)"), std::string::npos) << log;
  EXPECT_NE(log.find("classify (model vlp16-semantickitti-thinned.yaml"), std::string::npos) << log;
  const auto a = outputs(dir / "a");
  for (int i = 0; i < 52; ++i) {
    char n[8];
    std::snprintf(n, sizeof n, "%06d", i);
    ASSERT_EQ(a.count(std::string("points/") + n + ".u8"), 1U) << n;
    const terraind::LabelGrid g = terraind::files::read_grid_files(dir / "a" / "grids" / n);
    int near_obstacles = 0;
    const int c = g.geometry.cells / 2;
    for (int iy = c - 6; iy <= c + 6; ++iy) {
      for (int ix = c - 6; ix <= c + 6; ++ix) near_obstacles += g.at(ix, iy) == terraind::Terrain::Obstacle ? 1 : 0;
    }
    if (i > 0 && i < 51) {
      EXPECT_GE(near_obstacles, 20) << n;  // within 3 m, in every full revolution
    }
  }
  EXPECT_EQ(a.count("grids/000052.pgm"), 0U);
  const std::string& commands = a.at("commands.log");
  EXPECT_EQ(std::count(commands.begin(), commands.end(), '\n'), 53);  // one a scan, and the stop on shutdown
  std::istringstream plan(a.at("plan.csv"));
  std::string line;
  std::getline(plan, line);
  int rows = 0;
  while (std::getline(plan, line)) {
    ++rows;
    EXPECT_NE(line.find(",stop,0.00,0.00,-1,0,"), std::string::npos) << line;
  }
  EXPECT_EQ(rows, 52);
  const std::string mj = slurp(dir / "a" / "metrics.json");
  EXPECT_NE(mj.find("\"packets_received\": 1902"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"scans_total\": 52"), std::string::npos);
}

TEST(DaemonReplay, ScanFolderGivesOneGridPerScan) {
  const t::TempDir tmp("replay-scans");
  const auto& dir = tmp.path();
  const auto model = t::model_file(dir);
  const auto scans = t::data("kitti-odometry-00/velodyne");
  ASSERT_EQ(replay(dir / "a", model, "1", "--scans", scans, "hdl64e-kitti.yaml"), 0);
  const auto a = outputs(dir / "a");
  for (int i = 0; i < 6; ++i) {
    char n[8];
    std::snprintf(n, sizeof n, "%06d", i);
    ASSERT_EQ(a.count(std::string("points/") + n + ".u8"), 1U) << n;
    // One label per input point, same order (KITTI layout: 16 bytes per point).
    EXPECT_EQ(a.at(std::string("points/") + n + ".u8").size() * 16,
              fs::file_size(scans / (std::string(n) + ".bin")));
  }
  // Stamped with the folder's clock (times.txt of KITTI odometry starts at 0 s).
  EXPECT_EQ(a.at("commands.log").rfind("(0000000000.000000) can0 100#", 0), 0U)
      << a.at("commands.log").substr(0, 80);
  // Files that are not all numbered: the outputs go by position in the folder, as logged.
  const fs::path mixed = dir / "mixed";
  fs::create_directories(mixed);
  fs::copy_file(scans / "000003.bin", mixed / "000003.bin");
  fs::copy_file(scans / "000004.bin", mixed / "scan-b.bin");
  ASSERT_EQ(replay(dir / "m", model, "1", "--scans", mixed, "hdl64e-kitti.yaml"), 0);
  const auto m = outputs(dir / "m");
  EXPECT_EQ(m.count("points/000000.u8"), 1U);
  EXPECT_EQ(m.count("points/000001.u8"), 1U);
  EXPECT_EQ(m.count("points/000003.u8"), 0U);
  EXPECT_NE(slurp(dir.string() + "/m.log").find("outputs named by position"), std::string::npos);
}

// The packets stop in the middle of a revolution (a network outage, a sensor reset) and come
// back 3 s later, going on where they stopped: the open revolution is dropped and counted, not
// completed by the later packets and handed out as a fresh scan with half of it 3 s old. The
// capture replayed whole gives the same scans but that one, whole.
TEST(DaemonReplay, PacketsThatStopMidRevolutionLeaveItStale) {
  const t::TempDir tmp("replay_gap");
  const auto& dir = tmp.path();
  std::vector<terraind::hal::Datagram> in;
  {
    terraind::hal::PcapSource src({t::data("velodyne/pcap/hdl32e-monterey.pcap"), 2368, 0});
    terraind::hal::Datagram d;
    while (in.size() < 1000 && src.next(d, 0) == terraind::hal::ReadStatus::Ok) in.push_back(d);
  }
  ASSERT_EQ(in.size(), 1000U);
  auto write = [&](const fs::path& pcap, std::int64_t gap_ns) {
    terraind::hal::PcapWriter w(pcap);
    for (std::size_t i = 0; i < in.size(); ++i) {
      terraind::hal::Datagram d = in[i];
      if (i >= 320) d.arrival_ns += gap_ns;
      ASSERT_TRUE(w.write(d)) << w.error();
    }
    ASSERT_TRUE(w.close()) << w.error();
  };
  write(dir / "whole.pcap", 0);
  write(dir / "gap.pcap", 3'000'000'000);
  const auto model = t::source_dir() / "config/models/hdl64e-semantickitti-geometry.yaml";
  ASSERT_EQ(replay(dir / "whole", model, "1", "--pcap", dir / "whole.pcap", "hdl32e.yaml"), 0);
  ASSERT_EQ(replay(dir / "gap", model, "1", "--pcap", dir / "gap.pcap", "hdl32e.yaml"), 0);
  EXPECT_NE(slurp(dir / "whole" / "metrics.json").find("\"revolutions_stale\": 0,"), std::string::npos);
  const std::string mj = slurp(dir / "gap" / "metrics.json");
  EXPECT_NE(mj.find("\"revolutions_stale\": 1,"), std::string::npos) << mj;
  EXPECT_NE(slurp(dir.string() + "/gap.log").find(" warning lidar packets stopped for more than lidar.max_packet_gap_ms"),
            std::string::npos)
      << slurp(dir.string() + "/gap.log");
  // the per-point outputs, named by scan number: their point counts in order. The dropped
  // revolution's number is missing from the gap's outputs.
  auto sizes = [](const fs::path& out, std::vector<std::string>& names) {
    std::map<std::string, std::uintmax_t> files;
    for (const auto& e : fs::directory_iterator(out / "points")) files[e.path().filename().string()] = e.file_size();
    std::vector<std::uintmax_t> n;
    for (const auto& [name, size] : files) {
      names.push_back(name);
      n.push_back(size);
    }
    return n;
  };
  std::vector<std::string> whole_names, gap_names;
  const auto whole = sizes(dir / "whole", whole_names), gap = sizes(dir / "gap", gap_names);
  ASSERT_GE(whole.size(), 4U);
  ASSERT_EQ(gap.size(), whole.size());
  EXPECT_EQ(whole_names.back(), "000006.u8");
  EXPECT_EQ(gap_names.back(), "000007.u8");
  int smaller = 0;
  for (std::size_t i = 0; i < whole.size(); ++i) {
    if (gap[i] == whole[i]) continue;
    EXPECT_LT(gap[i], whole[i]) << i;  // the revolution after the gap holds only what came after it
    ++smaller;
  }
  EXPECT_EQ(smaller, 1);
}

// A lidar that keeps turning but sees nothing ahead (a covered or dirty window, dead lasers,
// fog): its scans are complete and on time, but the grid ahead is Unknown. The planner refuses
// the unseen corridors and the vehicle stops, counted in metrics.json; the same scans whole
// drive. (Real KITTI scans, cut to their points behind the sensor, or to one point.)
TEST(DaemonReplay, ALidarBlindAheadStopsTheVehicle) {
  const t::TempDir tmp("replay-blind");
  const auto& dir = tmp.path();
  const auto model = t::model_file(dir);
  const auto scans = t::data("kitti-odometry-00/velodyne");
  const fs::path rear = dir / "rear", blind = dir / "blind";
  fs::create_directories(rear);
  fs::create_directories(blind);
  for (int i = 0; i < 6; ++i) {
    char n[16];
    std::snprintf(n, sizeof n, "%06d.bin", i);
    const std::string all = slurp((scans / n).string());
    std::string behind;
    for (std::size_t k = 0; k + 16 <= all.size(); k += 16) {
      float x = 0.0F;
      std::memcpy(&x, all.data() + k, sizeof x);
      if (x < 0.0F) behind.append(all, k, 16);
    }
    ASSERT_GT(behind.size(), 16U * 10000U);
    std::ofstream(rear / n, std::ios::binary) << behind;
    std::ofstream(blind / n, std::ios::binary) << all.substr(0, 16);
  }
  const auto plans = [](const std::string& csv, int& drive, int& unseen_lines) {
    std::istringstream in(csv);
    std::string line;
    std::getline(in, line);  // header
    drive = unseen_lines = 0;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      if (line.find(",drive,") != std::string::npos) ++drive;
      if (line.substr(line.rfind(',') + 1) != "0") ++unseen_lines;
    }
    return n;
  };
  int drive = 0, unseen = 0;
  ASSERT_EQ(replay(dir / "whole", model, "1", "--scans", scans, "hdl64e-kitti.yaml"), 0);
  ASSERT_EQ(plans(slurp((dir / "whole/plan.csv").string()), drive, unseen), 6);
  EXPECT_EQ(drive, 6);
  EXPECT_EQ(unseen, 0);
  EXPECT_NE(slurp((dir / "whole/metrics.json").string()).find("\"plan_unseen\": {\"refused\": 0, \"stops\": 0}"),
            std::string::npos);
  for (const fs::path& in : {rear, blind}) {
    const fs::path out = dir / ("out-" + in.filename().string());
    ASSERT_EQ(replay(out, model, "1", "--scans", in, "hdl64e-kitti.yaml"), 0) << in;
    ASSERT_EQ(plans(slurp((out / "plan.csv").string()), drive, unseen), 6) << in;
    EXPECT_EQ(drive, 0) << in;
    EXPECT_EQ(unseen, 6) << in;
    const std::string metrics = slurp((out / "metrics.json").string());
    EXPECT_NE(metrics.find("\"stops\": 6}"), std::string::npos) << in << "\n" << metrics;
    const std::string log = slurp(out.string() + ".log");
    EXPECT_NE(log.find(" warning scan 0: no path: "), std::string::npos) << log;
  }
}

// A folder of scans from a lidar that is no Velodyne (RELLIS-3D's Ouster OS1-64, KITTI layout)
// with its configuration (lidar.sensor auto, no calibration): the points need no decoder, so
// replay runs the pipeline without one instead of refusing to start, and its first scan's
// labels are those `terraind classify` gives the same scan (nothing carried yet).
TEST(DaemonReplay, AScanFolderOfAnotherLidarNeedsNoVelodyneDecoder) {
  const t::TempDir tmp("replay-ouster");
  const auto& dir = tmp.path();
  const auto model = t::source_dir() / "config/models/os1-rellis.yaml";
  const auto scans = t::data("rellis3d-00000");
  ASSERT_EQ(replay(dir / "a", model, "1", "--scans", scans, "rellis-os1.yaml"), 0) << slurp(dir.string() + "/a.log");
  EXPECT_NE(slurp(dir.string() + "/a.log").find("stage absent: decode, assemble (the scans arrive as points"),
            std::string::npos);
  const std::string cmd = std::string(TERRAIND_BINARY) + " classify --config " +
                          (t::source_dir() / "config/examples/rellis-os1.yaml").string() + " --model " +
                          model.string() + " --in " + (scans / "000104.bin").string() + " --points-out " +
                          (dir / "c.u8").string() + " --grid-out " + (dir / "c").string() + " > " +
                          (dir / "c.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir / "c.log");
  // Named by the scan's own number, so that they pair with 000104.label.
  EXPECT_FALSE(fs::exists(dir / "a" / "points" / "000000.u8"));
  const std::string replayed = slurp(dir / "a" / "points" / "000104.u8");
  EXPECT_EQ(replayed.size(), 131072U);
  EXPECT_EQ(replayed, slurp(dir / "c.u8"));
  EXPECT_EQ(slurp(dir / "a" / "grids" / "000104.pgm"), slurp(dir / "c.pgm"));
  const std::string mj = slurp(dir / "a" / "metrics.json");
  EXPECT_NE(mj.find("\"scans_total\": 1"), std::string::npos) << mj;
  // The nine runs of rellis-os1.yaml disagree on some cells; classify says on how many.
  const auto at = mj.find("\"mrf_disputed_cells\": ");
  ASSERT_NE(at, std::string::npos) << mj;
  const long disputed = std::stol(mj.substr(at + 22));
  EXPECT_GT(disputed, 100);
  EXPECT_NE(slurp(dir / "c.log").find("in 9 runs (" + std::to_string(disputed) + " cells disputed)"), std::string::npos)
      << slurp(dir / "c.log");
  // Packets still need the sensor: run with the same configuration refuses to start.
  const std::string run = "timeout 20 " + std::string(TERRAIND_BINARY) + " run --config " +
                          (t::source_dir() / "config/examples/rellis-os1.yaml").string() +
                          " --set model.path=" + model.string() + " > " + (dir / "r.log").string() + " 2>&1";
  EXPECT_NE(std::system(run.c_str()), 0);
  EXPECT_NE(slurp(dir / "r.log").find("lidar.sensor is 'auto'"), std::string::npos) << slurp(dir / "r.log");
}

// With egomotion (the example configuration: ICP on virtual scans, carry-over), the replayed
// grids hold the classification of the blind zone round the car from the scans before; with
// egomotion.source none that zone stays Unknown. Every scan after the first is registered.
TEST(DaemonReplay, EgomotionCarriesTheGridIntoTheBlindZone) {
  const t::TempDir tmp("replay-ego");
  const auto& dir = tmp.path();
  const auto model = t::source_dir() / "config/models/hdl64e-semantickitti.yaml";
  const auto scans = t::data("semantickitti/sequences/00/velodyne");
  for (const char* source : {"icp", "none"}) {
    const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                            (t::source_dir() / "config/examples/hdl64e-kitti.yaml").string() +
                            " --scans " + scans.string() + " --set model.path=" + model.string() +
                            " --set egomotion.source=" + source +
                            (std::string(source) == "none" ? " --set tracking.enabled=false" : "") +
                            " --out " + (dir / source).string() +
                            " > " + (dir / source).string() + ".log 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir.string() + "/" + source + ".log");
  }
  auto blind_labelled = [&](const char* source, int scan) {
    char n[16];
    std::snprintf(n, sizeof n, "%06d", scan);
    const terraind::LabelGrid g = terraind::files::read_grid_files(dir / source / "grids" / n);
    int labelled = 0;
    for (int iy = 0; iy < g.geometry.cells; ++iy) {
      for (int ix = 0; ix < g.geometry.cells; ++ix) {
        const double x = g.geometry.center_m(ix), y = g.geometry.center_m(iy);
        if (std::hypot(x, y) < 3.0 && g.at(ix, iy) != terraind::Terrain::Unknown) ++labelled;
      }
    }
    return labelled;
  };
  // The blind zone inside 3 m holds about 108 cells.
  EXPECT_EQ(blind_labelled("icp", 0), blind_labelled("none", 0));  // nothing to carry yet
  for (int k = 1; k < 10; ++k) {
    std::printf("scan %d: blind-zone cells labelled %d with egomotion, %d without\n", k,
                blind_labelled("icp", k), blind_labelled("none", k));
  }
  // The car drives about 0.7 m per scan: the zone ahead of it was seen from further back and
  // fills scan by scan (measured 3, 11, 22, 34, 44, 55, 64, 75 cells in scans 2-9; the zone
  // beside and behind the car was never seen), while without egomotion it stays empty.
  for (int k = 5; k < 10; ++k) {
    EXPECT_GT(blind_labelled("icp", k), 25) << "scan " << k;
    EXPECT_LT(blind_labelled("none", k), 10) << "scan " << k;
  }
  EXPECT_GT(blind_labelled("icp", 9), 60);
  const std::string mj = slurp(dir / "icp" / "metrics.json");
  EXPECT_NE(mj.find("\"egomotion_matched\": 9"), std::string::npos) << mj;
  EXPECT_NE(mj.find("\"egomotion_lost\": 0"), std::string::npos);
  EXPECT_NE(slurp(dir / "none" / "metrics.json").find("\"egomotion_matched\": 0"), std::string::npos);
}

TEST(DaemonReplay, BadArgumentsNameTheProblem) {
  const t::TempDir tmp("replay-bad");
  const auto& dir = tmp.path();
  const std::string base = std::string(TERRAIND_BINARY) + " replay --config " +
                           (t::source_dir() / "config/examples/hdl32e.yaml").string();
  const std::string log = (dir / "log").string();
  EXPECT_NE(std::system((base + " --out " + dir.string() + " > " + log + " 2>&1").c_str()), 0);
  EXPECT_NE(slurp(log).find("--pcap FILE or --scans DIR"), std::string::npos) << slurp(log);
  EXPECT_NE(std::system((base + " --pcap missing.pcap --set model.path= --out " + dir.string() +
                         " > " + log + " 2>&1").c_str()), 0);
  EXPECT_NE(slurp(log).find("missing.pcap"), std::string::npos) << slurp(log);
}
