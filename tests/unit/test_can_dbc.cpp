// An independent DBC decoder (Debian's python3-canmatrix) reads a commands.log written by the
// log back-end with docs/terraind.dbc; the decoded values must be what was encoded, and the
// decoder's own CRC (recomputed in Python from its definition) must agree. The replay tables of
// docs/can.md are what tests/eval/replay_table.py prints for today's binary.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "terraind/hal/can_bus.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"
#include "test_data.hpp"

using namespace terraind;

namespace {

/// The python3 that has canmatrix: the one on PATH, else Debian's /usr/bin/python3.
std::string python_with_canmatrix() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import canmatrix.formats' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return {};
}

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int rc = ::pclose(p);
  if (rc != 0) out += "\n<exit " + std::to_string(rc) + ">";
  return out;
}

double field(const std::string& line, const std::string& key) {
  const auto at = line.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(line.c_str() + at + key.size() + 4, nullptr);
}

}  // namespace

TEST(CanDbc, CanmatrixDecodesCommandsLogAsEncoded) {
  const std::string py = python_with_canmatrix();
  if (py.empty()) GTEST_SKIP() << "python3-canmatrix is not installed (Debian package python3-canmatrix)";
  const auto log = std::filesystem::temp_directory_path() /
                   ("terraind-dbc-" + std::to_string(::getpid()) + ".log");
  std::vector<vehicle::DriveCommand> sent;
  std::vector<vehicle::StatusReport> sent_status;
  {
    auto bus = hal::open_can_log(log, "can0");
    for (int i = 0; i < 40; ++i) {
      vehicle::DriveCommand c;
      c.speed_mps = i < 30 ? 0.25 * i : 0.0;
      c.steering_deg = 29.99 * std::sin(0.4 * i);
      c.mode = i < 30 ? vehicle::DriveMode::Drive
                      : (i < 35 ? vehicle::DriveMode::Stop : vehicle::DriveMode::EmergencyStop);
      c.alive_counter = static_cast<std::uint8_t>(i % 16);
      hal::CanFrame f;
      f.id = vehicle::kDefaultDriveCommandId;
      f.dlc = 8;
      f.stamp_ns = 1'700'000'000'000'000'000LL + i * 100'000'000LL;
      vehicle::encode_drive_command(c, static_cast<std::uint16_t>(f.id), f.data.data());
      ASSERT_EQ(bus->send(f), 1);
      sent.push_back(c);
      vehicle::StatusReport s;
      s.state = i < 30 ? vehicle::SafetyState::Driving : vehicle::SafetyState::Stopped;
      s.reasons = i < 30 ? 0 : vehicle::kReasonLidarStale;
      s.alive_counter = c.alive_counter;
      s.scan_age_ms = static_cast<std::uint16_t>(17 * i);
      s.template_index = static_cast<std::uint8_t>(i);
      s.plan_time_ms = 0.1 * i;
      f.id = vehicle::kDefaultStatusId;
      vehicle::encode_status(s, static_cast<std::uint16_t>(f.id), f.data.data());
      ASSERT_EQ(bus->send(f), 1);
      sent_status.push_back(s);
    }
  }
  const auto script = test::source_dir() / "tests/tools/decode_can_log.py";
  const auto dbc = test::source_dir() / "docs/terraind.dbc";
  const std::string out =
      run(py + " " + script.string() + " " + dbc.string() + " " + log.string() + " 2>/dev/null");
  std::vector<std::string> lines;
  for (std::size_t b = 0, e; b < out.size(); b = e + 1) {
    e = out.find('\n', b);
    if (e == std::string::npos) e = out.size();
    if (e > b) lines.push_back(out.substr(b, e - b));
  }
  ASSERT_EQ(lines.size(), 80U) << out;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const std::string& d = lines[2 * i];
    const std::string& s = lines[2 * i + 1];
    ASSERT_NE(d.find("\"frame\": \"DriveCommand\""), std::string::npos) << d;
    EXPECT_NE(d.find("\"crc_ok\": true"), std::string::npos) << d;
    EXPECT_NEAR(field(d, "speed_mps"), sent[i].speed_mps, 0.0051) << d;
    EXPECT_NEAR(field(d, "steering_deg"), sent[i].steering_deg, 0.0051) << d;
    EXPECT_EQ(field(d, "mode"), static_cast<double>(sent[i].mode)) << d;
    EXPECT_EQ(field(d, "alive_counter"), static_cast<double>(i % 16)) << d;
    ASSERT_NE(s.find("\"frame\": \"Status\""), std::string::npos) << s;
    EXPECT_NE(s.find("\"crc_ok\": true"), std::string::npos) << s;
    EXPECT_EQ(field(s, "state"), static_cast<double>(sent_status[i].state)) << s;
    EXPECT_EQ(field(s, "reasons"), static_cast<double>(sent_status[i].reasons)) << s;
    EXPECT_EQ(field(s, "scan_age_ms"), static_cast<double>(sent_status[i].scan_age_ms)) << s;
    EXPECT_EQ(field(s, "template_index"), static_cast<double>(i)) << s;
    EXPECT_NEAR(field(s, "plan_time_ms"), sent_status[i].plan_time_ms, 0.051) << s;
  }
  std::filesystem::remove(log);
}

TEST(CanDbc, TheReplayTablesOfTheDocsAreTheReplaysOwn) {
  // docs/can.md shows decoded commands of replayed SemanticKITTI sequences 01 and 10; they
  // must be what the replay sends now, not what it sent when the page was written.
  const std::string py = python_with_canmatrix();
  if (py.empty()) GTEST_SKIP() << "python3-canmatrix is not installed (Debian package python3-canmatrix)";
  const std::string out = run("cd '" + test::source_dir().string() + "' && TERRAIND='" + TERRAIND_BINARY + "' " + py +
                              " tests/eval/replay_table.py 01 10 2>&1");
  std::ifstream f(test::source_dir() / "docs/can.md");
  std::stringstream docs;
  docs << f.rdbuf();
  int tables = 0;
  for (std::size_t at = out.find("#### Sequence"); at != std::string::npos; at = out.find("#### Sequence", at + 1)) {
    const std::size_t end = out.find("\n\n", out.find("|---|", at));  // the table ends at a blank line
    ASSERT_NE(end, std::string::npos) << out;
    const std::string table = out.substr(at, end - at + 1);
    EXPECT_NE(docs.str().find(table), std::string::npos)
        << "docs/can.md does not hold this table (regenerate it with tests/eval/replay_table.py):\n"
        << table;
    ++tables;
  }
  EXPECT_EQ(tables, 2) << out;
}
