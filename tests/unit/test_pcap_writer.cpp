// pcap writer: a real capture written out and read back with libpcap directly.
#include <gtest/gtest.h>
#include <pcap/pcap.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "capture_frames.hpp"
#include "terraind/hal/pcap_writer.hpp"
#include "test_data.hpp"

using terraind::hal::Datagram;
using terraind::hal::PcapWriter;
using terraind::hal::PcapWriterConfig;
using terraind::test::CapturedDatagram;

namespace {

std::filesystem::path temp_file(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("terraind-pcapw-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

Datagram to_datagram(const CapturedDatagram& f) {
  Datagram d;
  std::copy(f.payload.begin(), f.payload.end(), d.bytes.begin());
  d.size = f.payload.size();
  d.arrival_ns = f.stamp_ns;
  d.src_ip = f.src_ip;
  d.dst_ip = f.dst_ip;
  d.src_port = f.src_port;
  d.dst_port = f.dst_port;
  return d;
}

std::uint32_t file_magic(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::uint8_t b[4] = {};
  in.read(reinterpret_cast<char*>(b), 4);
  return static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8U) |
         (static_cast<std::uint32_t>(b[2]) << 16U) | (static_cast<std::uint32_t>(b[3]) << 24U);
}

/// One's-complement sum over 16-bit words, folded (0xFFFF for a correct checksum).
std::uint16_t ones_sum(const std::uint8_t* p, std::size_t n, std::uint32_t acc = 0) {
  for (std::size_t i = 0; i + 1 < n; i += 2) acc += (static_cast<std::uint32_t>(p[i]) << 8U) | p[i + 1];
  if (n % 2 != 0) acc += static_cast<std::uint32_t>(p[n - 1]) << 8U;
  while (acc >> 16U) acc = (acc & 0xFFFFU) + (acc >> 16U);
  return static_cast<std::uint16_t>(acc);
}

struct Frame {
  pcap_pkthdr header;
  std::vector<std::uint8_t> bytes;
};

std::vector<Frame> raw_frames(const std::filesystem::path& p, int& linktype) {
  std::vector<char> err(PCAP_ERRBUF_SIZE, '\0');
  pcap_t* pc = pcap_open_offline_with_tstamp_precision(p.c_str(), PCAP_TSTAMP_PRECISION_NANO, err.data());
  EXPECT_NE(pc, nullptr) << err.data();
  std::vector<Frame> out;
  if (pc == nullptr) return out;
  linktype = pcap_datalink(pc);
  pcap_pkthdr* h = nullptr;
  const u_char* d = nullptr;
  while (pcap_next_ex(pc, &h, &d) == 1) out.push_back(Frame{*h, std::vector<std::uint8_t>(d, d + h->caplen)});
  pcap_close(pc);
  return out;
}

}  // namespace

TEST(PcapWriter, RealCaptureRoundTripsThroughLibpcap) {
  const auto original = terraind::test::read_udp_datagrams(
      terraind::test::data("velodyne/pcap/hdl32e-short.pcap"));
  ASSERT_EQ(original.size(), 100U);
  const auto file = temp_file("roundtrip.pcap");
  {
    PcapWriter w(file);
    for (const auto& f : original) ASSERT_TRUE(w.write(to_datagram(f))) << w.error();
    EXPECT_EQ(w.frames(), 100U);
    ASSERT_TRUE(w.close());
  }
  // Classic microsecond pcap, as the sensor's own captures are.
  EXPECT_EQ(file_magic(file), 0xa1b2c3d4U);
  const auto back = terraind::test::read_udp_datagrams(file);
  ASSERT_EQ(back.size(), original.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].payload, original[i].payload) << i;
    EXPECT_EQ(back[i].stamp_ns, original[i].stamp_ns) << i;
    EXPECT_EQ(back[i].src_ip, original[i].src_ip) << i;    // 192.168.1.201
    EXPECT_EQ(back[i].dst_ip, original[i].dst_ip) << i;    // 255.255.255.255
    EXPECT_EQ(back[i].src_port, original[i].src_port) << i;
    EXPECT_EQ(back[i].dst_port, original[i].dst_port) << i;
  }
  // Well-formed headers: Ethernet link type, IPv4 and UDP checksums that verify, and the
  // broadcast destination kept as the broadcast MAC.
  int linktype = -1;
  const auto frames = raw_frames(file, linktype);
  EXPECT_EQ(linktype, DLT_EN10MB);
  ASSERT_EQ(frames.size(), 100U);
  for (const auto& fr : frames) {
    const std::uint8_t* f = fr.bytes.data();
    ASSERT_EQ(fr.header.caplen, fr.header.len);
    ASSERT_GE(fr.bytes.size(), 42U);
    for (int k = 0; k < 6; ++k) EXPECT_EQ(f[k], 0xFF);
    EXPECT_EQ(f[12], 0x08);
    EXPECT_EQ(f[13], 0x00);
    const std::uint8_t* ip = f + 14;
    EXPECT_EQ(ip[0], 0x45);
    EXPECT_EQ(ones_sum(ip, 20), 0xFFFF);
    const std::size_t udp_len = fr.bytes.size() - 34;
    EXPECT_EQ(static_cast<std::size_t>((ip[2] << 8) | ip[3]), fr.bytes.size() - 14);
    // UDP checksum over pseudo-header + segment.
    std::uint32_t pseudo = 17U + static_cast<std::uint32_t>(udp_len);
    const std::uint16_t s = ones_sum(ip + 12, 8, pseudo);
    EXPECT_EQ(ones_sum(ip + 20, udp_len, s), 0xFFFF);
  }
  std::filesystem::remove_all(file.parent_path());
}

TEST(PcapWriter, NanosecondStampsWhenAskedFor) {
  const auto file = temp_file("nano.pcap");
  Datagram d;
  d.size = 3;
  d.bytes[0] = 1;
  d.bytes[1] = 2;
  d.bytes[2] = 3;
  d.arrival_ns = 1'700'000'000'123'456'789LL;
  d.src_ip = 0x7F000001U;
  d.dst_ip = 0x7F000001U;
  d.src_port = 40000;
  d.dst_port = 2368;
  {
    PcapWriter w(file, PcapWriterConfig{.nanosecond = true});
    ASSERT_TRUE(w.write(d));
  }
  EXPECT_EQ(file_magic(file), 0xa1b23c4dU);
  auto back = terraind::test::read_udp_datagrams(file);
  ASSERT_EQ(back.size(), 1U);
  EXPECT_EQ(back[0].stamp_ns, d.arrival_ns);
  EXPECT_EQ(back[0].payload, (std::vector<std::uint8_t>{1, 2, 3}));
  // Microseconds (the default) keep the stamp to the microsecond.
  {
    PcapWriter w(file);
    ASSERT_TRUE(w.write(d));
  }
  back = terraind::test::read_udp_datagrams(file);
  ASSERT_EQ(back.size(), 1U);
  EXPECT_EQ(back[0].stamp_ns, 1'700'000'000'123'456'000LL);
  std::filesystem::remove_all(file.parent_path());
}

TEST(PcapWriter, ErrorsNameTheFile) {
  try {
    PcapWriter w("no-such-directory-for-terraind/x.pcap");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-directory-for-terraind/x.pcap"), std::string::npos)
        << e.what();
  }
  const auto file = temp_file("closed.pcap");
  PcapWriter w(file);
  ASSERT_TRUE(w.close());
  Datagram d;
  EXPECT_FALSE(w.write(d));
  EXPECT_NE(w.error().find("closed"), std::string::npos);
  std::filesystem::remove_all(file.parent_path());
}
