// can-utils log back-end: the `candump -l` line format, written and read back.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "terraind/hal/can_bus.hpp"

using namespace terraind::hal;

namespace {
std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("terraind-" + std::to_string(::getpid()) + "-" + name);
}
}  // namespace

TEST(CanLog, FormatsTheCandumpExample) {
  CanFrame f;
  f.id = 0x100;
  f.dlc = 8;
  f.data = {0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77};
  f.stamp_ns = 1700000000123456789LL;
  char line[kCanLogLineMax];
  const std::size_t n = format_can_log_line(f, "can0", line);
  EXPECT_EQ(std::string(line, n), "(1700000000.123456) can0 100#0011223344556677\n");
}

TEST(CanLog, FormatsExtendedRtrShortAndEarlyStamps) {
  char line[kCanLogLineMax];
  CanFrame e;
  e.id = 0x1ABCDEF;
  e.extended = true;
  e.dlc = 2;
  e.data[0] = 0xDE;
  e.data[1] = 0xAD;
  e.stamp_ns = 5'000'001'000LL;
  EXPECT_EQ(std::string(line, format_can_log_line(e, "vcan1", line)),
            "(0000000005.000001) vcan1 01ABCDEF#DEAD\n");
  CanFrame r;
  r.id = 0x7FF;
  r.rtr = true;
  r.stamp_ns = 1;
  EXPECT_EQ(std::string(line, format_can_log_line(r, "can0", line)),
            "(0000000000.000000) can0 7FF#R\n");
  r.dlc = 4;  // a remote request for four bytes keeps its length, as candump -l writes it
  const std::string with_dlc(line, format_can_log_line(r, "can0", line));
  EXPECT_EQ(with_dlc, "(0000000000.000000) can0 7FF#R4\n");
  CanFrame back;
  ASSERT_EQ(parse_can_log_line(with_dlc.data(), with_dlc.size(), back), CanLogParse::Ok);
  EXPECT_TRUE(back.rtr);
  EXPECT_EQ(back.dlc, 4);
  CanFrame z;
  z.id = 0x1;
  z.dlc = 0;
  z.stamp_ns = 1'500'000'000LL;
  EXPECT_EQ(std::string(line, format_can_log_line(z, "can0", line)),
            "(0000000001.500000) can0 001#\n");
}

TEST(CanLog, ParsesWhatItWritesAndRejectsGarbage) {
  CanFrame f;
  std::string iface;
  const std::string ok = "(1700000000.123456) can0 100#0011223344556677\n";
  ASSERT_EQ(parse_can_log_line(ok.data(), ok.size(), f, &iface), CanLogParse::Ok);
  EXPECT_EQ(iface, "can0");
  EXPECT_EQ(f.id, 0x100U);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[7], 0x77);
  EXPECT_EQ(f.stamp_ns, 1700000000123456000LL);
  for (const std::string bad :
       {"1700000000.123456 can0 100#00", "(1700000000.123456) can0 100#0", "(1.1) can0 1000#00",
        "(1.1) can0 800#00", "(1.1) can0 100#001122334455667788", "(x.1) can0 100#00",
        "(1.1) can0 10G#00", "(1.1)can0 100#00"}) {
    EXPECT_EQ(parse_can_log_line(bad.data(), bad.size(), f), CanLogParse::Malformed) << bad;
  }
  const std::string comment = "# written by terraind";
  EXPECT_EQ(parse_can_log_line(comment.data(), comment.size(), f), CanLogParse::Comment);
}

TEST(CanLog, BackendWritesOneLinePerFrameAndCounts) {
  const auto path = temp_file("log-backend.log");
  {
    auto bus = open_can_bus({.backend = "log", .interface = "can0", .log_path = path});
    EXPECT_EQ(bus->name(), "log:" + path.string());
    for (int i = 0; i < 5; ++i) {
      CanFrame f;
      f.id = 0x100;
      f.dlc = 8;
      f.data[1] = static_cast<std::uint8_t>(i);
      f.stamp_ns = 1'000'000'000LL * (10 + i);
      EXPECT_EQ(bus->send(f), 1);
    }
    CanFrame bad;
    bad.dlc = 9;
    EXPECT_EQ(bus->send(bad), -1);
    EXPECT_EQ(bus->stats().sent, 5U);
    EXPECT_EQ(bus->stats().send_errors, 1U);
  }
  std::ifstream in(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    CanFrame f;
    ASSERT_EQ(parse_can_log_line(line.data(), line.size(), f), CanLogParse::Ok) << line;
    EXPECT_EQ(f.data[1], n);
    EXPECT_EQ(f.stamp_ns, 1'000'000'000LL * (10 + n));
    ++n;
  }
  EXPECT_EQ(n, 5);
  std::filesystem::remove(path);
}

TEST(CanLog, OpenErrorsNameThePathAndBackend) {
  try {
    (void)open_can_bus({.backend = "log", .log_path = "/nonexistent-dir/x/commands.log"});
    FAIL() << "expected CanOpenError";
  } catch (const CanOpenError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x/commands.log"), std::string::npos);
  }
  EXPECT_THROW((void)open_can_bus({.backend = "carrier-pigeon"}), CanOpenError);
}

TEST(CanSocketCan, OpeningWithoutAfCanFailsClearly) {
  // This build machine's kernel has no AF_CAN: the real back-end must say so, not crash.
  // On a machine with vcan0/can0 it opens; then the interface name is what matters.
  try {
    auto bus = open_socketcan("terraind-none0");
    FAIL() << "an interface named terraind-none0 should not exist";
  } catch (const CanOpenError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("socketcan"), std::string::npos) << m;
    EXPECT_NE(m.find("terraind-none0"), std::string::npos) << m;
  }
}
