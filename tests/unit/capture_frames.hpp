// Reads the UDP datagrams of a classic pcap capture with libpcap directly, for tests that
// must not depend on the project's own pcap source (Ethernet / IPv4 / UDP only).
#pragma once

#include <pcap/pcap.h>

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace terraind::test {

struct CapturedDatagram {
  std::int64_t stamp_ns = 0;
  std::uint32_t src_ip = 0, dst_ip = 0;  ///< host byte order
  std::uint16_t src_port = 0, dst_port = 0;
  std::vector<std::uint8_t> payload;
};

inline std::vector<CapturedDatagram> read_udp_datagrams(const std::filesystem::path& file) {
  std::vector<char> err(PCAP_ERRBUF_SIZE, '\0');
  pcap_t* p = pcap_open_offline_with_tstamp_precision(file.c_str(), PCAP_TSTAMP_PRECISION_NANO,
                                                      err.data());
  if (p == nullptr) throw std::runtime_error("pcap_open_offline " + file.string() + ": " + err.data());
  std::vector<CapturedDatagram> out;
  pcap_pkthdr* h = nullptr;
  const u_char* d = nullptr;
  while (pcap_next_ex(p, &h, &d) == 1) {
    if (pcap_datalink(p) != DLT_EN10MB || h->caplen < 42) continue;
    if (d[12] != 0x08 || d[13] != 0x00) continue;  // IPv4
    const std::size_t ihl = static_cast<std::size_t>(d[14] & 0x0F) * 4;
    if (d[23] != 17 || h->caplen < 14 + ihl + 8) continue;  // UDP
    const u_char* ip = d + 14;
    const u_char* udp = ip + ihl;
    CapturedDatagram g;
    g.stamp_ns = static_cast<std::int64_t>(h->ts.tv_sec) * 1'000'000'000LL +
                 static_cast<std::int64_t>(h->ts.tv_usec);  // nanosecond precision requested
    auto be32 = [](const u_char* q) {
      return (static_cast<std::uint32_t>(q[0]) << 24U) | (static_cast<std::uint32_t>(q[1]) << 16U) |
             (static_cast<std::uint32_t>(q[2]) << 8U) | static_cast<std::uint32_t>(q[3]);
    };
    g.src_ip = be32(ip + 12);
    g.dst_ip = be32(ip + 16);
    g.src_port = static_cast<std::uint16_t>((udp[0] << 8U) | udp[1]);
    g.dst_port = static_cast<std::uint16_t>((udp[2] << 8U) | udp[3]);
    const std::size_t udp_len = static_cast<std::size_t>((udp[4] << 8U) | udp[5]);
    const std::size_t avail = h->caplen - 14 - ihl - 8;
    const std::size_t n = udp_len >= 8 && udp_len - 8 <= avail ? udp_len - 8 : avail;
    g.payload.assign(udp + 8, udp + 8 + n);
    out.push_back(std::move(g));
  }
  pcap_close(p);
  return out;
}

}  // namespace terraind::test
