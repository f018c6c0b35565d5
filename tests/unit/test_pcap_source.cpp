// pcap / pcapng replay: real captures, Linux cooked captures, truncated records, empty
// files, other link types, malformed frames; each gives a counted drop or a clear error.
#include <gtest/gtest.h>

#include <fstream>

#include "terraind/hal/pcap_source.hpp"
#include "test_data.hpp"
#include "velodyne_test_util.hpp"

using terraind::hal::Datagram;
using terraind::hal::PcapSource;
using terraind::hal::ReadStatus;
namespace t = terraind::test;

namespace {
std::vector<std::uint8_t> file_bytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::vector<std::uint8_t> v;
  char c = 0;
  while (f.get(c)) v.push_back(static_cast<std::uint8_t>(c));
  return v;
}
std::string open_error(const std::filesystem::path& p) {
  try {
    PcapSource s({.file = p});
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}
std::size_t count(PcapSource& s) {
  Datagram d;
  std::size_t n = 0;
  while (s.next(d, 0) == ReadStatus::Ok) ++n;
  return n;
}
}  // namespace

TEST(PcapSource, RealCapturesPortFilterAndPayloads) {
  PcapSource s({.file = t::data("velodyne/pcap/hdl32e-short.pcap"), .dst_port = 2368});
  Datagram d;
  ASSERT_EQ(s.next(d, 0), ReadStatus::Ok);
  EXPECT_EQ(d.size, 1206U);
  EXPECT_EQ(d.dst_port, 2368);
  EXPECT_EQ(d.bytes[0], 0xFF);
  EXPECT_EQ(d.bytes[1], 0xEE);
  EXPECT_EQ(d.bytes[1205], 0x21);
  // First record of the capture: 1355262377.969576 s (microsecond pcap, read in ns).
  EXPECT_EQ(d.arrival_ns, 1'355'262'377'969'576'000LL);
  EXPECT_EQ(1 + count(s), 91U);
  EXPECT_EQ(s.stats().filtered, 9U);  // the position packets on port 8308
  EXPECT_EQ(s.next(d, 0), ReadStatus::End);
  EXPECT_TRUE(s.warning().empty());

  PcapSource pos({.file = t::data("velodyne/pcap/vlp16-short.pcap"), .dst_port = 8308});
  ASSERT_EQ(pos.next(d, 0), ReadStatus::Ok);
  EXPECT_EQ(d.size, 512U);  // IPv4 header says 1234 bytes; the UDP length is right
  EXPECT_EQ(1 + count(pos), 16U);
  EXPECT_EQ(pos.stats().ip_length_mismatch, 16U);
  EXPECT_EQ(pos.stats().malformed, 0U);
}

TEST(PcapSource, TruncatedLastRecordIsReportedAndCounted) {
  PcapSource s({.file = t::data("velodyne/pcap/hdl64e-atwall.pcap"), .dst_port = 2368});
  EXPECT_EQ(count(s), 306U);
  Datagram d;
  EXPECT_EQ(s.next(d, 0), ReadStatus::End);
  EXPECT_EQ(s.stats().truncated_records, 1U);
  EXPECT_NE(s.warning().find("truncated"), std::string::npos);
  EXPECT_TRUE(s.error().empty());

  // The same cut made by hand in the middle of the 5th record of another capture.
  auto bytes = file_bytes(t::data("velodyne/pcap/hdl32e-short.pcap"));
  const std::size_t rec = 16 + 1248;
  bytes.resize(24 + 4 * rec + 16 + 600);
  t::PcapWriter w(1);
  w.bytes = bytes;
  const auto p = t::temp_file("cut.pcap");
  w.save(p);
  PcapSource c({.file = p});
  EXPECT_EQ(count(c), 4U);
  EXPECT_EQ(c.stats().truncated_records, 1U);
  // Cut inside a record header.
  bytes.resize(24 + 4 * rec + 7);
  w.bytes = bytes;
  w.save(p);
  PcapSource h({.file = p});
  EXPECT_EQ(count(h), 4U);
  EXPECT_EQ(h.stats().truncated_records, 1U);
}

TEST(PcapSource, EmptyFilesAndOtherLinkTypes) {
  const auto empty = t::temp_file("empty.pcap");
  t::PcapWriter(1).save(empty);  // a header, no records
  PcapSource e({.file = empty});
  Datagram d;
  EXPECT_EQ(e.next(d, 0), ReadStatus::End);
  EXPECT_EQ(e.stats().datagrams, 0U);
  EXPECT_EQ(e.stats().truncated_records, 0U);

  const auto zero = t::temp_file("zero.pcap");
  { std::ofstream f(zero, std::ios::trunc); }
  EXPECT_NE(open_error(zero).find("zero.pcap"), std::string::npos);
  EXPECT_NE(open_error(t::temp_file("does-not-exist.pcap")).find("no such file"), std::string::npos);
  const auto text = t::temp_file("text.pcap");
  { std::ofstream f(text); f << "this is not a capture file at all\n"; }
  EXPECT_NE(open_error(text).find("not a readable pcap"), std::string::npos);

  const auto wifi = t::temp_file("wifi.pcap");
  t::PcapWriter(105).save(wifi);  // DLT_IEEE802_11
  const auto err = open_error(wifi);
  EXPECT_NE(err.find("link type 105"), std::string::npos) << err;
  EXPECT_NE(err.find("not supported"), std::string::npos) << err;
}

TEST(PcapSource, LinuxCookedCapturesAndPcapng) {
  const auto real = t::read_payloads(t::data("velodyne/pcap/hdl32e-short.pcap"));
  ASSERT_GE(real.size(), 2U);
  const auto ip = t::ipv4_udp(real[0].bytes, 2368);
  // SLL: packet type, ARPHRD_ETHER, address length 6, 8 address bytes, protocol 0x0800.
  std::vector<std::uint8_t> sll = {0, 0, 0, 1, 0, 6, 1, 2, 3, 4, 5, 6, 0, 0, 0x08, 0x00};
  sll.insert(sll.end(), ip.begin(), ip.end());
  // SLL2: protocol, reserved, interface index, ARPHRD type, packet type, address length, address.
  std::vector<std::uint8_t> sll2 = {0x08, 0x00, 0, 0, 0, 0, 0, 2, 0, 1, 0, 6, 1, 2, 3, 4, 5, 6, 0, 0};
  sll2.insert(sll2.end(), ip.begin(), ip.end());
  for (auto [dlt, frame] : {std::pair{113U, sll}, std::pair{276U, sll2}}) {
    t::PcapWriter w(dlt);
    w.record(frame, 10, 5);
    const auto p = t::temp_file("cooked.pcap");
    w.save(p);
    PcapSource s({.file = p, .dst_port = 2368});
    EXPECT_EQ(s.link_type(), static_cast<int>(dlt));
    Datagram d;
    ASSERT_EQ(s.next(d, 0), ReadStatus::Ok) << dlt;
    ASSERT_EQ(d.size, 1206U);
    EXPECT_TRUE(std::equal(real[0].bytes.begin(), real[0].bytes.end(), d.bytes.begin()));
    EXPECT_EQ(d.arrival_ns, 10'000'005'000LL);
    EXPECT_EQ(d.src_ip, 0xC0A801C9U);
  }

  // pcapng: section header, interface description (Ethernet, microseconds), one enhanced
  // packet block.
  std::vector<std::uint8_t> ng;
  auto le32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) ng.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF));
  };
  le32(0x0A0D0D0A); le32(28); le32(0x1A2B3C4D); le32(0x00000001);  // version 1.0
  le32(0xFFFFFFFF); le32(0xFFFFFFFF); le32(28);
  le32(1); le32(20); le32(1); le32(65535); le32(20);  // linktype 1, snaplen
  const auto eth = t::ethernet(ip);
  const auto padded = static_cast<std::uint32_t>((eth.size() + 3) / 4 * 4);
  le32(6); le32(32 + padded); le32(0); le32(0); le32(1'000'000);  // ts = 1 s
  le32(static_cast<std::uint32_t>(eth.size())); le32(static_cast<std::uint32_t>(eth.size()));
  ng.insert(ng.end(), eth.begin(), eth.end());
  ng.resize(ng.size() + (padded - eth.size()), 0);
  le32(32 + padded);
  const auto p = t::temp_file("one.pcapng");
  { std::ofstream f(p, std::ios::binary); f.write(reinterpret_cast<const char*>(ng.data()), static_cast<std::streamsize>(ng.size())); }
  PcapSource s({.file = p});
  Datagram d;
  ASSERT_EQ(s.next(d, 0), ReadStatus::Ok);
  EXPECT_EQ(d.size, 1206U);
  EXPECT_EQ(d.arrival_ns, 1'000'000'000LL);
  EXPECT_EQ(s.next(d, 0), ReadStatus::End);
}

TEST(PcapSource, MalformedFramesAreCountedByReason) {
  std::vector<std::uint8_t> payload(1206, 0x11);
  t::PcapWriter w(1);
  w.record(t::ethernet(t::ipv4_udp(payload, 2368), 0x0800, true), 1, 0);  // VLAN: fine
  auto bad_ihl = t::ipv4_udp(payload, 2368);
  bad_ihl[0] = 0x43;  // IHL 3 words
  w.record(t::ethernet(bad_ihl), 1, 1);
  auto bad_udp = t::ipv4_udp(payload, 2368);
  bad_udp[24] = 0xFF;  // UDP length beyond the IP datagram
  w.record(t::ethernet(bad_udp), 1, 2);
  w.record(t::ethernet(t::ipv4_udp(payload, 2368, 0x2000)), 1, 3);  // more fragments
  w.record(t::ethernet(t::ipv4_udp(payload, 2368), 0x86DD), 1, 4);  // IPv6
  w.record(t::ethernet(t::ipv4_udp(std::vector<std::uint8_t>(1700, 1), 2368)), 1, 5);  // oversized
  auto snapped = t::ethernet(t::ipv4_udp(payload, 2368));
  snapped.resize(200);
  w.record(snapped, 1, 6, 1248);  // captured with a 200-byte snaplen
  w.record({0x01, 0x02}, 1, 7);   // runt frame
  w.record(t::ethernet(t::ipv4_udp(payload, 9999)), 1, 8);  // other port
  const auto p = t::temp_file("malformed.pcap");
  w.save(p);
  PcapSource s({.file = p, .dst_port = 2368});
  Datagram d;
  ASSERT_EQ(s.next(d, 0), ReadStatus::Ok);
  EXPECT_EQ(d.size, 1206U);
  EXPECT_EQ(s.next(d, 0), ReadStatus::End);
  const auto& st = s.stats();
  EXPECT_EQ(st.datagrams, 1U);
  EXPECT_EQ(st.malformed, 3U);  // IHL, UDP length, runt
  EXPECT_EQ(st.ip_fragments, 1U);
  EXPECT_EQ(st.non_udp, 1U);
  EXPECT_EQ(st.oversized, 1U);
  EXPECT_EQ(st.snapped_records, 1U);
  EXPECT_EQ(st.filtered, 1U);
}
