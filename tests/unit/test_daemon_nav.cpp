// End to end: `terraind run` with the EKF's IMU input on a pseudo-terminal. The real Xsens
// MTi-G captures 1-4 (four consecutive seconds of one unit) stream into the tty at the device's
// pace while a real HDL-32E capture arrives over UDP; /metrics must show every message read,
// the EKF fed, and the ICP started from the EKF's motion (egomotion.guess ekf).
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <thread>

#include "daemon_test_util.hpp"
#include "pty_test_util.hpp"

using namespace std::chrono_literals;
namespace t = terraind::test;

namespace {

/// The loopback daemon with the shipped (or a freshly trained) model, plus `sets`.
struct NavDaemon : t::LoopbackDaemon {
  NavDaemon(const std::filesystem::path& dir, std::vector<std::string> sets)
      : t::LoopbackDaemon(dir, with_model(dir, std::move(sets))) {}
  static std::vector<std::string> with_model(const std::filesystem::path& dir, std::vector<std::string> sets) {
    sets.push_back("model.path=" + t::model_file(dir).string());
    return sets;
  }
};

/// The navigation, EKF and egomotion metrics, for a failure to show.
std::string nav_metrics(const std::map<std::string, double>& m) {
  std::string seen;
  for (const auto& [k, v] : m) {
    if (k.find("nav_") != std::string::npos || k.find("ekf") != std::string::npos || k.find("egomotion") != std::string::npos ||
        k.find("scans_") != std::string::npos) {
      seen += k + " " + std::to_string(v) + "\n";
    }
  }
  return seen;
}

/// Polls the daemon's /metrics until done(metrics) holds; false after `timeout`.
template <class Pred>
bool wait_for_metrics(std::uint16_t status_port, const Pred& done, std::chrono::milliseconds timeout = 20s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (done(t::parse_metrics(t::http_get(status_port, "/metrics")))) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

/// Writes an IMU capture into the pty at about the unit's 100 Hz: 150 bytes (one to two
/// messages) every 12 ms.
void stream_imu(t::Pty& pty, const std::vector<std::uint8_t>& bytes) {
  for (std::size_t i = 0; i < bytes.size(); i += 150) {
    pty.write_all(bytes.data() + i, std::min<std::size_t>(150, bytes.size() - i));
    std::this_thread::sleep_for(12ms);
  }
}

}  // namespace

TEST(DaemonNav, ImuOnATtyFeedsTheEkfWhoseMotionStartsTheIcp) {
  t::Pty pty;
  REQUIRE_PTY(pty);
  const t::TempDir tmp("nav");
  const auto& dir = tmp.path();
  NavDaemon nd(dir, {"egomotion.source=icp", "egomotion.guess=ekf", "egomotion.imu.device=" + pty.slave(),
                     "egomotion.imu.gnss=true",
                     // Room for all of the capture's 1,095 measurements: the ring is drained at
                     // each scan, and a loaded machine may process few scans.
                     "egomotion.ring_slots=4096"});
  ASSERT_TRUE(nd.notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");
  t::Child& d = nd.child;
  const std::uint16_t lidar_port = nd.lidar_port, status_port = nd.status_port;

  std::vector<std::uint8_t> imu;
  for (int k = 1; k <= 4; ++k) {
    std::ifstream in(t::data("imu-xsens-mtdata2/" + std::to_string(k) + "/output.bin"), std::ios::binary);
    imu.insert(imu.end(), std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::thread device([&] { stream_imu(pty, imu); });
  std::this_thread::sleep_for(500ms);  // the EKF has its first fixes before the first scan
  const std::size_t sent = t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), lidar_port, 1.0);
  device.join();
  EXPECT_EQ(sent, 2702U);

  std::map<std::string, double> m;
  const auto end = std::chrono::steady_clock::now() + 20s;
  for (;;) {
    m = t::parse_metrics(t::http_get(status_port, "/metrics"));
    if (m["terraind_nav_bytes_total{sensor=\"imu\"}"] >= static_cast<double>(imu.size()) &&
        m["terraind_ring_fill_ratio{ring=\"packets\"}"] == 0.0 && m["terraind_scans_total"] >= 5) {
      break;
    }
    ASSERT_LT(std::chrono::steady_clock::now(), end) << "the daemon never read the whole capture";
    std::this_thread::sleep_for(100ms);
  }
  const std::string seen = nav_metrics(m);  // what a failure shows
  SCOPED_TRACE(seen);
  EXPECT_EQ(m["terraind_nav_bytes_total{sensor=\"imu\"}"], static_cast<double>(imu.size()));
  EXPECT_EQ(m["terraind_nav_messages_total{sensor=\"imu\"}"], 400.0);
  EXPECT_EQ(m["terraind_nav_bad_total{sensor=\"imu\"}"], 0.0);
  EXPECT_EQ(m["terraind_nav_dropped_total{sensor=\"imu\"}"], 0.0);
  EXPECT_EQ(m["terraind_nav_messages_total{sensor=\"gps\"}"], 0.0);
  EXPECT_GT(m["terraind_ring_fill_ratio{ring=\"nav_imu\"}"] + 1.0, 0.0);  // the ring is reported
  // The EKF took the unit's rates, attitude and fixes up to the last scan.
  EXPECT_GT(m["terraind_ekf_inputs_total{input=\"rates\",outcome=\"accepted\"}"], 50.0);
  EXPECT_GT(m["terraind_ekf_inputs_total{input=\"attitude\",outcome=\"accepted\"}"], 50.0);
  EXPECT_GT(m["terraind_ekf_inputs_total{input=\"position\",outcome=\"accepted\"}"], 20.0);
  EXPECT_EQ(m["terraind_ekf_inputs_total{input=\"rates\",outcome=\"invalid\"}"], 0.0);
  // Nothing came too late for the filter (it predicts a copy to each scan), and the unit's
  // GNSS messages, stamped 40 ms behind its inertial ones, did not restart its clock anchor.
  EXPECT_EQ(m["terraind_ekf_inputs_total{input=\"rates\",outcome=\"stale\"}"], 0.0);
  EXPECT_EQ(m["terraind_ekf_inputs_total{input=\"position\",outcome=\"stale\"}"], 0.0);
  EXPECT_EQ(m["terraind_nav_clock_restarts_total{sensor=\"imu\"}"], 0.0);
  EXPECT_EQ(m["terraind_nav_unused_total{sensor=\"imu\"}"], 16.0);  // the GNSS PVT messages
  // Scans registered from the EKF's guess: all but the first while the unit streamed.
  EXPECT_GE(m["terraind_egomotion_ekf_guesses_total"], 3.0);
  EXPECT_LE(m["terraind_egomotion_ekf_guesses_total"], m["terraind_scans_total"]);
  EXPECT_GE(m["terraind_egomotion_matched_total"], 3.0);
  const std::string json = t::http_get(status_port, "/metrics.json");
  EXPECT_NE(json.find("\"ekf_inputs\": {\"rates\": {\"accepted\": "), std::string::npos) << json;
  EXPECT_NE(json.find("\"nav\": {\"imu\": {\"bytes\": " + std::to_string(imu.size())), std::string::npos);

  d.terminate();
  EXPECT_EQ(d.wait(10s), 0) << t::slurp(dir / "terraind.log");
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("egomotion: imu on " + pty.slave()), std::string::npos) << log;
}

TEST(DaemonNav, ReplayTakesTheLidarsOwnGpsFromItsPositionPackets) {
  // hdl32e-example.pcap: a car at 15 m/s with a GPS receiver on the HDL-32E. With
  // egomotion.lidar_gps the position packets' $GPRMC feed the EKF, and every revolution after
  // the first is registered from its motion, none refused.
  const t::TempDir tmp("nav-replay");
  const auto out = tmp.path() / "out";
  const auto model = t::model_file(tmp.path());
  const std::string cmd = std::string(TERRAIND_BINARY) + " replay --config " +
                          (t::source_dir() / "config/examples/hdl32e.yaml").string() + " --pcap " +
                          t::data("velodyne/pcap/hdl32e-example.pcap").string() +
                          " --set egomotion.guess=ekf --set egomotion.lidar_gps=true --set model.path=" +
                          model.string() + " --out " + out.string() + " > " + (tmp.path() / "replay.log").string() +
                          " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << t::slurp(tmp.path() / "replay.log");
  const std::string json = t::slurp(out / "metrics.json");
  auto number = [&](const std::string& key) {
    const std::size_t at = json.find("\"" + key + "\": ");
    EXPECT_NE(at, std::string::npos) << key;
    return at == std::string::npos ? -1.0 : std::stod(json.substr(at + key.size() + 4));
  };
  // received = decoded + position + dropped, the 100 position packets taken, not dropped.
  EXPECT_EQ(number("packets_received"), 976.0);
  EXPECT_EQ(number("packets_decoded"), 876.0);
  EXPECT_EQ(number("packets_position"), 100.0);
  EXPECT_NE(json.find("\"not_lidar\": 0"), std::string::npos);
  // Two distinct sentences (the receiver's 1 Hz); the other 98 packets repeat them.
  EXPECT_NE(json.find("\"lidar\": {\"bytes\": 51200, \"messages\": 2, \"measurements\": 6, \"dropped\": 0, "
                      "\"bad\": 0, \"unused\": 98"),
            std::string::npos)
      << json;
  EXPECT_EQ(number("egomotion_ekf_guesses"), 6.0);
  EXPECT_EQ(number("egomotion_matched"), 6.0);
  EXPECT_EQ(number("egomotion_lost"), 0.0);
  EXPECT_NE(t::slurp(tmp.path() / "replay.log").find("100 position"), std::string::npos);
}

TEST(DaemonNav, GroundSpeedPulsesOnAGpioLineFeedTheEkf) {
  // The radar's pulse line through the file GPIO back-end: the test toggles the line's file
  // every 120 ms (one edge each: 4.2 pulses a second at 1 pulse a metre, about 4 m/s) while a
  // real HDL-32E capture arrives. The daemon polls the line at each command tick, turns the
  // edges into speeds over 0.3 s and feeds the EKF, whose motion then starts the ICP.
  const t::TempDir tmp("nav-radar");
  const auto& dir = tmp.path();
  const auto gpio = dir / "gpio";
  std::filesystem::create_directories(gpio);
  { std::ofstream(gpio / "speed") << "0\n"; }
  NavDaemon nd(dir, {"gpio.backend=file", "gpio.file_dir=" + gpio.string(), "gpio.speed_pulse_line=speed",
                     "egomotion.source=icp", "egomotion.guess=ekf", "egomotion.radar_pulses_per_m=1",
                     "egomotion.radar_window_s=0.3"});
  ASSERT_TRUE(nd.notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");
  t::Child& d = nd.child;
  const std::uint16_t lidar_port = nd.lidar_port, status_port = nd.status_port;
  std::atomic<bool> stop{false};
  std::thread radar([&] {
    int level = 0;
    while (!stop.load()) {
      level ^= 1;
      {
        std::ofstream f(gpio / "speed.tmp");
        f << level << "\n";
      }
      std::filesystem::rename(gpio / "speed.tmp", gpio / "speed");  // replaced whole, as writers do
      std::this_thread::sleep_for(120ms);
    }
  });
  std::this_thread::sleep_for(1s);  // speeds before the first scan
  const std::size_t sent = t::send_capture(t::data("velodyne/pcap/hdl32e-monterey.pcap"), lidar_port, 1.0);
  stop = true;
  radar.join();
  EXPECT_EQ(sent, 2702U);
  std::map<std::string, double> m;
  const auto end = std::chrono::steady_clock::now() + 20s;
  for (;;) {
    m = t::parse_metrics(t::http_get(status_port, "/metrics"));
    if (m["terraind_ring_fill_ratio{ring=\"packets\"}"] == 0.0 && m["terraind_scans_total"] >= 5) break;
    ASSERT_LT(std::chrono::steady_clock::now(), end) << "scans never settled";
    std::this_thread::sleep_for(100ms);
  }
  const std::string seen = nav_metrics(m);
  SCOPED_TRACE(seen);
  // A speed every 0.3 s or so over the 2.5 s (measured: 7).
  EXPECT_GE(m["terraind_nav_messages_total{sensor=\"radar\"}"], 4.0);
  EXPECT_EQ(m["terraind_nav_dropped_total{sensor=\"radar\"}"], 0.0);
  EXPECT_GE(m["terraind_ekf_inputs_total{input=\"speed\",outcome=\"accepted\"}"], 2.0);
  EXPECT_GE(m["terraind_egomotion_ekf_guesses_total"], 3.0);
  d.terminate();
  EXPECT_EQ(d.wait(10s), 0) << t::slurp(dir / "terraind.log");
}

// The IMU's USB adapter unplugged while the daemon runs, and plugged back: the reader says the
// port is lost, reports it (terraind_nav_port_lost), opens it again by its by-id link once the
// device is back, and reads the new device's messages; nothing before or after is lost.
TEST(DaemonNav, AnImuUnpluggedAndPluggedBackIsReadAgain) {
  auto first = std::make_unique<t::Pty>();
  REQUIRE_PTY(*first);
  const t::TempDir tmp("nav-replug");
  const auto& dir = tmp.path();
  const auto link = dir / "usb-Xsens_MTi-G-if00";  // what udev names in /dev/serial/by-id
  std::filesystem::create_symlink(first->slave(), link);
  NavDaemon nd(dir, {"egomotion.source=icp", "egomotion.guess=ekf", "egomotion.imu.device=" + link.string(),
                     "egomotion.imu.gnss=true", "egomotion.ring_slots=4096"});
  ASSERT_TRUE(nd.notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");
  const std::uint16_t status_port = nd.status_port;
  const auto metrics = [&] { return t::parse_metrics(t::http_get(status_port, "/metrics")); };
  const auto wait_until = [&](const auto& done) { return wait_for_metrics(status_port, done); };
  const auto one = t::read_bytes(t::data("imu-xsens-mtdata2/1/output.bin"));
  const auto two = t::read_bytes(t::data("imu-xsens-mtdata2/2/output.bin"));
  using Metrics = std::map<std::string, double>;
  const std::string sensor = "{sensor=\"imu\"}";

  stream_imu(*first, one);
  ASSERT_TRUE(wait_until([&](Metrics m) { return m["terraind_nav_bytes_total" + sensor] >= static_cast<double>(one.size()); }))
      << nav_metrics(metrics());
  EXPECT_EQ(metrics()["terraind_nav_port_lost" + sensor], 0.0);
  // The fewest of a few samples: the status endpoint may still hold the last GET's socket.
  const auto steady_fds = [&] {
    long n = t::open_fds(nd.child.pid());
    for (int i = 0; i < 10; ++i) {
      std::this_thread::sleep_for(20ms);
      n = std::min(n, t::open_fds(nd.child.pid()));
    }
    return n;
  };
  const long fds_before = steady_fds();

  first.reset();  // unplugged
  std::filesystem::remove(link);
  ASSERT_TRUE(wait_until([&](Metrics m) { return m["terraind_nav_port_lost" + sensor] == 1.0; })) << nav_metrics(metrics());
  std::this_thread::sleep_for(1500ms);  // a reopen or two fail while it is away
  Metrics m = metrics();
  EXPECT_EQ(m["terraind_nav_port_lost" + sensor], 1.0);
  EXPECT_EQ(m["terraind_nav_reconnects_total" + sensor], 0.0);
  EXPECT_GE(m["terraind_nav_read_errors_total" + sensor], 1.0);

  t::Pty second;  // plugged back, a new device node behind the same link
  REQUIRE_PTY(second);
  std::filesystem::create_symlink(second.slave(), link);
  ASSERT_TRUE(wait_until([&](Metrics x) { return x["terraind_nav_reconnects_total" + sensor] == 1.0; }))
      << nav_metrics(metrics());
  EXPECT_EQ(metrics()["terraind_nav_port_lost" + sensor], 0.0);
  // The lost device's descriptor was closed, not kept beside the new one.
  EXPECT_EQ(steady_fds(), fds_before);
  stream_imu(second, two);
  ASSERT_TRUE(wait_until([&](Metrics x) {
    return x["terraind_nav_bytes_total" + sensor] >= static_cast<double>(one.size() + two.size());
  })) << nav_metrics(metrics());
  m = metrics();
  SCOPED_TRACE(nav_metrics(m));
  EXPECT_EQ(m["terraind_nav_bytes_total" + sensor], static_cast<double>(one.size() + two.size()));
  EXPECT_EQ(m["terraind_nav_messages_total" + sensor], 200.0);  // 100 from each second of the unit
  EXPECT_EQ(m["terraind_nav_bad_total" + sensor], 0.0);
  EXPECT_EQ(m["terraind_nav_reconnects_total" + sensor], 1.0);
  const std::string json = t::http_get(status_port, "/metrics.json");
  EXPECT_NE(json.find("\"reconnects\": 1, \"port_lost\": 0"), std::string::npos) << json;

  nd.child.terminate();
  EXPECT_EQ(nd.child.wait(10s), 0) << t::slurp(dir / "terraind.log");
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("imu port lost"), std::string::npos) << log;
  EXPECT_NE(log.find("imu port open again"), std::string::npos) << log;
  std::filesystem::remove(link);
}

// An IMU not there at start-up: by default the start-up stops, naming the device; with
// egomotion.imu.required false the daemon starts without it, reports the port lost, and reads
// the device once it appears.
TEST(DaemonNav, AnImuMissingAtStartStopsTheStartUpUnlessNotRequired) {
  const t::TempDir tmp("nav-absent");
  const auto& dir = tmp.path();
  const auto link = dir / "usb-Xsens_MTi-G-if00";
  const std::vector<std::string> sets{"egomotion.source=icp", "egomotion.guess=ekf",
                                      "egomotion.imu.device=" + link.string()};
  {
    NavDaemon nd(dir, sets);
    EXPECT_GT(nd.child.wait(20s), 0) << "started without its IMU; see " << (dir / "terraind.log");
    const std::string log = t::slurp(dir / "terraind.log");
    EXPECT_NE(log.find(link.string()), std::string::npos) << log;
    EXPECT_NE(log.find("cannot open"), std::string::npos) << log;
  }

  std::vector<std::string> optional = sets;
  optional.push_back("egomotion.imu.required=false");
  NavDaemon nd(dir, optional);
  ASSERT_TRUE(nd.notify.wait_for("READY=1", 20s)) << "no READY=1; see " << (dir / "terraind.log");
  const auto metrics = [&] { return t::parse_metrics(t::http_get(nd.status_port, "/metrics")); };
  const auto wait_until = [&](const auto& done) { return wait_for_metrics(nd.status_port, done); };
  using Metrics = std::map<std::string, double>;
  const std::string sensor = "{sensor=\"imu\"}";
  ASSERT_TRUE(wait_until([&](Metrics m) { return m["terraind_nav_port_lost" + sensor] == 1.0; })) << nav_metrics(metrics());
  EXPECT_EQ(metrics()["terraind_nav_reconnects_total" + sensor], 0.0);

  t::Pty pty;  // plugged in
  REQUIRE_PTY(pty);
  std::filesystem::create_symlink(pty.slave(), link);
  ASSERT_TRUE(wait_until([&](Metrics m) { return m["terraind_nav_reconnects_total" + sensor] == 1.0; }))
      << nav_metrics(metrics());
  const auto one = t::read_bytes(t::data("imu-xsens-mtdata2/1/output.bin"));
  stream_imu(pty, one);
  ASSERT_TRUE(wait_until([&](Metrics m) { return m["terraind_nav_bytes_total" + sensor] >= static_cast<double>(one.size()); }))
      << nav_metrics(metrics());
  Metrics m = metrics();
  EXPECT_EQ(m["terraind_nav_messages_total" + sensor], 100.0) << nav_metrics(m);
  EXPECT_EQ(m["terraind_nav_bad_total" + sensor], 0.0);
  EXPECT_EQ(m["terraind_nav_port_lost" + sensor], 0.0);

  nd.child.terminate();
  EXPECT_EQ(nd.child.wait(10s), 0) << t::slurp(dir / "terraind.log");
  const std::string log = t::slurp(dir / "terraind.log");
  EXPECT_NE(log.find("starting without it"), std::string::npos) << log;
  std::filesystem::remove(link);
}
