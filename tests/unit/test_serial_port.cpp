// Serial ports: the termios back-end on a real pseudo-terminal (a tty with the kernel's line
// discipline, as a USB-serial adapter has), carrying the real Xsens and GPS recordings of
// ../shared/data, and the file replay back-end.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "terraind/hal/nmea.hpp"
#include "terraind/hal/serial_port.hpp"
#include "terraind/hal/xbus.hpp"
#include "pty_test_util.hpp"
#include "test_data.hpp"

namespace hal = terraind::hal;
namespace xbus = terraind::hal::xbus;

namespace {

using terraind::test::Pty;

/// Writes `bytes` into the pty from a thread, in `chunk`-byte pieces a little apart (a
/// device sends messages, not one burst), while the port reads them; returns what it read.
std::vector<std::uint8_t> carry(Pty& pty, hal::SerialPort& port, const std::vector<std::uint8_t>& bytes,
                                std::size_t chunk) {
  std::thread device([&] {
    for (std::size_t i = 0; i < bytes.size(); i += chunk) {
      pty.write_all(bytes.data() + i, std::min(chunk, bytes.size() - i));
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 256> buf{};
  std::int64_t last = 0;
  while (got.size() < bytes.size()) {
    const hal::SerialRead r = port.read(buf, 2'000'000'000);
    if (r.status != hal::ReadStatus::Ok) {
      ADD_FAILURE() << "read stopped after " << got.size() << " of " << bytes.size() << " bytes: " << port.error();
      break;
    }
    EXPECT_GE(r.arrival_ns, last);
    last = r.arrival_ns;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  device.join();
  return got;
}

}  // namespace

TEST(SerialPort, CarriesARealXsensCaptureThroughATtyUnchanged) {
  // output.bin is binary: it holds CR (0x0D), XON/XOFF (0x11 / 0x13) and 0xFF bytes that a
  // tty not in raw mode would translate, swallow or hold back waiting for a newline.
  const auto bytes = terraind::test::read_bytes(terraind::test::data("imu-xsens-mtdata2/1/output.bin"));
  ASSERT_NE(std::find(bytes.begin(), bytes.end(), 0x0D), bytes.end());
  ASSERT_NE(std::find(bytes.begin(), bytes.end(), 0x11), bytes.end());
  Pty pty;
  REQUIRE_PTY(pty);
  hal::TtySerialPort port({pty.slave(), 115200});
  const auto got = carry(pty, port, bytes, 97);
  EXPECT_EQ(got, bytes);
  xbus::Framer framer;
  std::size_t messages = 0;
  for (std::size_t i = 0; i < got.size();) {
    i += framer.write(got.data() + i, got.size() - i);
    xbus::Message m;
    while (framer.next(m)) {
      xbus::MtData2 d;
      EXPECT_EQ(xbus::parse_mtdata2(m.payload, d).status, xbus::Status::Ok);
      ++messages;
    }
  }
  EXPECT_EQ(messages, 100U);
  EXPECT_EQ(framer.counters().bad_checksum, 0U);
  const hal::SerialStats& s = port.stats();
  EXPECT_EQ(s.bytes, bytes.size());
  EXPECT_GT(s.reads, 1U);
  EXPECT_EQ(s.errors, 0U);
}

TEST(SerialPort, CarriesAGpsLogSentenceForSentence) {
  // A u-blox NEO-M8N: CR LF line ends, which a tty with ICRNL would turn into LF LF.
  const auto bytes = terraind::test::read_bytes(terraind::test::data("gnss-nmea/neo-m8n.log"));
  ASSERT_NE(std::find(bytes.begin(), bytes.end(), 0x0D), bytes.end());
  auto count = [](const std::vector<std::uint8_t>& b) {
    hal::nmea::LineAssembler lines;
    hal::nmea::Counters c;
    for (std::uint8_t x : b) {
      if (lines.push(x)) {
        hal::nmea::Sentence s;
        c.count(hal::nmea::parse_sentence(lines.data(), lines.size(), s));
      }
    }
    return c;
  };
  Pty pty;
  REQUIRE_PTY(pty);
  hal::TtySerialPort port({pty.slave(), 9600});
  const auto got = carry(pty, port, bytes, 80);
  EXPECT_EQ(got, bytes);
  const hal::nmea::Counters direct = count(bytes), through = count(got);
  EXPECT_GE(direct.ok, 10U);
  EXPECT_GT(direct.ok + direct.unsupported, 50U);
  EXPECT_EQ(through.ok, direct.ok);
  EXPECT_EQ(through.unsupported, direct.unsupported);
  EXPECT_EQ(through.bad_checksum, direct.bad_checksum);
}

TEST(SerialPort, WritesReachTheDeviceAndSilenceIsATimeout) {
  Pty pty;
  REQUIRE_PTY(pty);
  hal::TtySerialPort port({pty.slave(), 921600});
  // GoToConfig (MID 0x30), as a host sends it to an MTi.
  std::array<std::uint8_t, 8> msg{};
  const std::size_t n = xbus::encode(0x30, {}, msg);
  ASSERT_EQ(n, 5U);
  ASSERT_TRUE(port.write({msg.data(), n})) << port.error();
  std::array<std::uint8_t, 16> back{};
  pollfd p{pty.master(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 2000), 1);
  ASSERT_EQ(::read(pty.master(), back.data(), back.size()), 5);
  EXPECT_EQ(std::memcmp(back.data(), msg.data(), 5), 0);  // no output processing either

  std::array<std::uint8_t, 16> buf{};
  const auto t0 = std::chrono::steady_clock::now();
  const hal::SerialRead r = port.read(buf, 30'000'000);
  EXPECT_EQ(r.status, hal::ReadStatus::Timeout);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(29));
  EXPECT_EQ(port.read(buf, 0).status, hal::ReadStatus::Timeout);
  EXPECT_EQ(port.stats().timeouts, 2U);

  // The device's end goes away (a USB adapter unplugged): an error, not an endless timeout.
  pty.close();
  const hal::SerialRead gone = port.read(buf, 500'000'000);
  EXPECT_EQ(gone.status, hal::ReadStatus::Error);
  EXPECT_NE(port.error().find(pty.slave()), std::string::npos) << port.error();
  EXPECT_EQ(port.stats().errors, 1U);
}

// A USB adapter unplugged and plugged back: udev removes its /dev/serial/by-id link and makes
// it again for the new device node. Here the link is a symlink to one pty's slave, then to
// another's; the port, opened by the link, reads the second device after reopen().
TEST(SerialPort, ALostTtyIsOpenedAgainByItsPathWhenItComesBack) {
  auto first = std::make_unique<Pty>();
  REQUIRE_PTY(*first);
  const std::filesystem::path link = testing::TempDir() + "terraind-serial-by-id-" + std::to_string(::getpid());
  std::filesystem::remove(link);
  std::filesystem::create_symlink(first->slave(), link);
  hal::TtySerialPort port({link.string(), 460800});
  const std::vector<std::uint8_t> one = terraind::test::read_bytes(terraind::test::data("imu-xsens-mtdata2/1/output.bin"));
  EXPECT_EQ(carry(*first, port, one, 64), one);

  first.reset();  // unplugged: the device's end hangs up, the link goes
  std::filesystem::remove(link);
  std::array<std::uint8_t, 64> buf{};
  EXPECT_EQ(port.read(buf, 500'000'000).status, hal::ReadStatus::Error);
  EXPECT_FALSE(port.reopen());
  EXPECT_NE(port.error().find(link.string()), std::string::npos) << port.error();
  EXPECT_NE(port.error().find("cannot open"), std::string::npos) << port.error();
  // Still lost: reads fail at once (they do not wait on a closed descriptor) and are counted.
  const std::uint64_t errors = port.stats().errors;
  EXPECT_EQ(port.read(buf, 500'000'000).status, hal::ReadStatus::Error);
  EXPECT_EQ(port.stats().errors, errors + 1);
  EXPECT_FALSE(port.write(std::vector<std::uint8_t>{0xFA}));
  EXPECT_EQ(port.stats().reopens, 0U);

  Pty second;  // plugged back: a new device node behind the same link
  REQUIRE_PTY(second);
  std::filesystem::create_symlink(second.slave(), link);
  ASSERT_TRUE(port.reopen()) << port.error();
  EXPECT_EQ(port.stats().reopens, 1U);
  EXPECT_EQ(port.error(), "");
  const std::vector<std::uint8_t> two = terraind::test::read_bytes(terraind::test::data("imu-xsens-mtdata2/2/output.bin"));
  EXPECT_EQ(carry(second, port, two, 64), two);
  std::filesystem::remove(link);

  // A recording is not reopened.
  hal::FileSerialPort file(terraind::test::data("imu-xsens-mtdata2/3/output.bin").string());
  EXPECT_FALSE(file.reopen());
  EXPECT_NE(file.error().find("not reopened"), std::string::npos) << file.error();
}

TEST(SerialPort, BadDevicesAndRatesAreRefusedByName) {
  auto message = [](const hal::TtyConfig& c) {
    try {
      hal::TtySerialPort port(c);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(opened)");
  };
  std::string m = message({"/dev/terraind-no-such-tty", 115200});
  EXPECT_NE(m.find("/dev/terraind-no-such-tty"), std::string::npos) << m;
  EXPECT_NE(m.find("cannot open"), std::string::npos) << m;
  // A plain file where the device should be (a configuration naming the wrong path).
  const std::string file = testing::TempDir() + "terraind-serial-not-a-tty";
  std::ofstream(file) << "not a tty\n";
  m = message({file, 115200});
  std::remove(file.c_str());
  EXPECT_NE(m.find("not a terminal"), std::string::npos) << m;
  Pty pty;
  REQUIRE_PTY(pty);
  m = message({pty.slave(), 12345});
  EXPECT_NE(m.find("12345"), std::string::npos) << m;
  EXPECT_NE(m.find("baud"), std::string::npos) << m;
  unsigned speed = 0;
  EXPECT_TRUE(hal::tty_speed(460800, speed));
  EXPECT_FALSE(hal::tty_speed(0, speed));
}

TEST(SerialPort, FileReplayGivesTheRecordedBytesThenEnd) {
  const auto path = terraind::test::data("imu-xsens-mtdata2/3/output.bin");
  const auto bytes = terraind::test::read_bytes(path);
  hal::FileSerialPort port(path.string(), 50);
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 256> buf{};
  for (;;) {
    const hal::SerialRead r = port.read(buf, 0);
    if (r.status != hal::ReadStatus::Ok) {
      EXPECT_EQ(r.status, hal::ReadStatus::End);
      break;
    }
    EXPECT_LE(r.bytes, 50U);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  EXPECT_EQ(got, bytes);
  EXPECT_EQ(port.stats().bytes, bytes.size());
  EXPECT_TRUE(port.write(std::vector<std::uint8_t>{0xFA, 0xFF, 0x30, 0x00, 0xD1}));
  EXPECT_EQ(port.written_bytes(), 5U);
  EXPECT_THROW(hal::FileSerialPort("../shared/data/no-such-recording.bin"), std::runtime_error);
}
