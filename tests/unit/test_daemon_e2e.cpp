// End to end: `terraind run` on config/examples/loopback.yaml, a real HDL-32E capture sent to it
// over UDP on 127.0.0.1, /metrics and the published grids read back, SIGTERM, clean exit.
#include <gtest/gtest.h>

#include <fstream>

#include "daemon_test_util.hpp"
#include "terraind/daemon/telemetry.hpp"
#include "terraind/hal/can_bus.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {

std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

struct GridReceiver {
  int fd = -1;
  std::uint16_t port = 0;
  GridReceiver() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    int big = 8 << 20;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
  }
  ~GridReceiver() { ::close(fd); }
  std::vector<std::vector<std::uint8_t>> drain() const {
    std::vector<std::vector<std::uint8_t>> v;
    std::vector<std::uint8_t> buf(70000);
    for (;;) {
      const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT);
      if (n <= 0) break;
      v.emplace_back(buf.begin(), buf.begin() + n);
    }
    return v;
  }
};

/// Sends `count` datagrams of `size` bytes to 127.0.0.1:port from the loopback address `from`
/// (all of 127/8 is this host). Returns the number sent.
int send_from(const char* from, std::uint16_t port, std::size_t size, int count) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in src{};
  src.sin_family = AF_INET;
  ::inet_pton(AF_INET, from, &src.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0) {
    ::close(fd);
    return 0;
  }
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const std::vector<std::uint8_t> bytes(size, 0xAB);
  int sent = 0;
  for (int i = 0; i < count; ++i) {
    sent += ::sendto(fd, bytes.data(), size, 0, reinterpret_cast<sockaddr*>(&to), sizeof to) ==
                    static_cast<ssize_t>(size) ? 1 : 0;
    std::this_thread::sleep_for(1ms);
  }
  ::close(fd);
  return sent;
}

}  // namespace

TEST(DaemonE2E, LoopbackCaptureThroughRunCountsAddUpAndExitsCleanly) {
  const t::TempDir tmp("e2e");
  const auto& dir = tmp.path();
  const auto model = t::model_file(dir);
  const std::uint16_t lidar_port = t::free_port(SOCK_DGRAM);
  const std::uint16_t status_port = t::free_port(SOCK_STREAM);
  GridReceiver grids;
  t::NotifySocket notify(dir / "notify.sock");
  const auto can_log = dir / "commands.log";
  t::Child d({TERRAIND_BINARY, "run", "--config",
              (t::source_dir() / "config/examples/loopback.yaml").string(), "--set",
              "lidar.port=" + std::to_string(lidar_port), "--set", "lidar.source_address=127.0.0.1", "--set",
              "status.address=127.0.0.1:" + std::to_string(status_port), "--set",
              "status.grid_publish_address=127.0.0.1:" + std::to_string(grids.port), "--set",
              "can.log_path=" + can_log.string(), "--set", "model.path=" + model.string()},
             {notify.env()}, dir / "terraind.log");
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");

  // At the capture's own speed: about 1.5 s for its 2702 data packets (17 full revolutions).
  const std::size_t sent = t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"),
                                           lidar_port, 1.0);
  ASSERT_EQ(sent, 2702U);
  // A foreign sender's datagrams (from 127.0.0.2, not lidar.source_address) and the sensor's
  // own of the wrong size: each dropped under its own reason, every one counted.
  const int foreign = send_from("127.0.0.2", lidar_port, 1206, 30);
  const int wrong_size = send_from("127.0.0.1", lidar_port, 100, 25);
  ASSERT_EQ(foreign, 30);
  ASSERT_EQ(wrong_size, 25);

  // Wait until every received datagram is accounted for (decoded or dropped) and the ring is
  // empty: then the counters must add up exactly.
  const auto settled = t::settled_metrics(status_port, 2000, 20s);
  ASSERT_TRUE(settled.has_value()) << "counters never settled";
  auto m = *settled;
  const double rx = m["terraind_packets_received_total"];
  double dropped = 0;
  for (const char* r : {"ring_full", "oversized", "not_lidar", "malformed", "no_decoder", "late_or_duplicate",
                        "other_sender"}) {
    const std::string key = std::string("terraind_packets_dropped_total{reason=\"") + r + "\"}";
    ASSERT_EQ(m.count(key), 1U) << key;
    dropped += m[key];
  }
  EXPECT_EQ(rx, m["terraind_packets_decoded_total"] + dropped);
  EXPECT_LE(rx, static_cast<double>(sent) + foreign + wrong_size);  // loopback may drop in the kernel, never invent
  EXPECT_GE(m["terraind_packets_decoded_total"], 2000.0);
  EXPECT_EQ(m["terraind_packets_dropped_total{reason=\"no_decoder\"}"], 0.0);
  EXPECT_EQ(m["terraind_packets_dropped_total{reason=\"other_sender\"}"], 30.0);
  EXPECT_EQ(m["terraind_packets_dropped_total{reason=\"not_lidar\"}"], 25.0);
  EXPECT_EQ(m["terraind_commands_failed_total"], 0.0);
  EXPECT_EQ(m.count("terraind_commands_failed_total"), 1U);
  EXPECT_GE(m["terraind_grids_published_total"], m["terraind_scans_total"]);
  // Every revolution completes; on a loaded machine some are dropped whole (counted) so the
  // pipeline keeps up, but most are processed.
  EXPECT_GE(m["terraind_scans_total"] + m["terraind_scans_dropped_total"], 15.0)
      << "scans " << m["terraind_scans_total"] << " dropped " << m["terraind_scans_dropped_total"];
  EXPECT_GE(m["terraind_scans_total"], 5.0);
  EXPECT_EQ(m.count("terraind_scans_dropped_total"), 1U);
  EXPECT_GE(m["terraind_commands_total"], m["terraind_scans_total"]);
  EXPECT_EQ(m.count("terraind_deadline_misses_total{stage=\"end_to_end\"}"), 1U);
  EXPECT_EQ(m.count("terraind_stage_seconds{stage=\"classify\",quantile=\"0.99\"}"), 1U);
  EXPECT_GT(m["terraind_stage_seconds{stage=\"classify\",quantile=\"0.5\"}"], 0.0);
  EXPECT_GT(m["terraind_stage_seconds{stage=\"end_to_end\",quantile=\"0.99\"}"], 0.0);

  // Status page and picture.
  int code = 0;
  const std::string page = t::http_get(status_port, "/", &code);
  EXPECT_EQ(code, 200);
  EXPECT_NE(page.find("grid.png"), std::string::npos);
  const std::string png = t::http_get(status_port, "/grid.png", &code);
  EXPECT_EQ(code, 200);
  ASSERT_GT(png.size(), 8U);
  EXPECT_EQ(png.substr(1, 3), "PNG");

  // Published grids: header as docs/monitoring.md describes, chunks cover the grid.
  const auto datagrams = grids.drain();
  ASSERT_FALSE(datagrams.empty());
  std::size_t complete = 0, track_datagrams = 0;
  for (const auto& g : datagrams) {
    if (g.size() >= 4 && le32(g.data()) == terraind::daemon::kTrackMagic) {
      // tracking is on in loopback.yaml: a track datagram after each grid (docs/monitoring.md)
      ASSERT_GE(g.size(), terraind::daemon::kTrackHeaderBytes);
      EXPECT_EQ(g[4] | g[5] << 8, terraind::daemon::kTrackVersion);
      EXPECT_EQ(g[6] | g[7] << 8, static_cast<int>(terraind::daemon::kTrackHeaderBytes));
      EXPECT_EQ(le32(g.data() + 28), terraind::daemon::kTrackRecordBytes);
      EXPECT_EQ(g.size(), terraind::daemon::kTrackHeaderBytes + le32(g.data() + 24) * terraind::daemon::kTrackRecordBytes);
      ++track_datagrams;
      continue;
    }
    ASSERT_GE(g.size(), terraind::daemon::kGridHeaderBytes);
    EXPECT_EQ(le32(g.data()), terraind::daemon::kGridMagic);
    EXPECT_EQ(g[4] | g[5] << 8, terraind::daemon::kGridVersion);
    const std::uint32_t w = le32(g.data() + 24), h = le32(g.data() + 28);
    EXPECT_EQ(w, 117U);  // 60 m / 0.51282 m
    EXPECT_EQ(h, 117U);
    EXPECT_EQ(le32(g.data() + 44), w * h);
    const std::uint32_t off = le32(g.data() + 48), n = le32(g.data() + 52);
    EXPECT_EQ(g.size(), terraind::daemon::kGridHeaderBytes + n);
    for (std::size_t i = terraind::daemon::kGridHeaderBytes; i < g.size(); ++i) {
      ASSERT_LE(g[i], 3) << "cell code out of range";
    }
    if (off == 0 && n == w * h) ++complete;
  }
  EXPECT_GT(complete, 0U);
  EXPECT_GT(track_datagrams, 0U);

  d.terminate();
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 10s));
  EXPECT_EQ(d.wait(15s), 0) << "see " << (dir / "terraind.log");

  // Commands written: a DriveCommand (and a Status) per processed scan and per idle command
  // period, each with a valid CRC and consecutive alive counters; the final one a stop frame.
  std::ifstream in(can_log);
  std::string line;
  std::size_t drive = 0, status = 0;
  terraind::vehicle::DriveCommand last;
  while (std::getline(in, line)) {
    terraind::hal::CanFrame f;
    ASSERT_EQ(terraind::hal::parse_can_log_line(line.data(), line.size(), f),
              terraind::hal::CanLogParse::Ok) << line;
    if (f.id == 0x100) {
      terraind::vehicle::DriveCommand c;
      ASSERT_EQ(terraind::vehicle::decode_drive_command(f.data.data(), f.dlc, 0x100, c),
                terraind::vehicle::FrameStatus::Ok) << line;
      EXPECT_EQ(c.alive_counter, drive % 16);
      last = c;
      ++drive;
    } else {
      ASSERT_EQ(f.id, 0x101U) << line;
      terraind::vehicle::StatusReport s;
      EXPECT_EQ(terraind::vehicle::decode_status(f.data.data(), f.dlc, 0x101, s),
                terraind::vehicle::FrameStatus::Ok) << line;
      ++status;
    }
  }
  EXPECT_GE(static_cast<double>(drive), m["terraind_commands_total"]);
  EXPECT_GE(static_cast<double>(drive), m["terraind_scans_total"]);
  EXPECT_EQ(status, drive);
  EXPECT_NE(last.mode, terraind::vehicle::DriveMode::Drive);
  // The daemon's last log line gives the final count: every command it sent is in the log.
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find(std::to_string(drive) + " commands"), std::string::npos) << log;
}
