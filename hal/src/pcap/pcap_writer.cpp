// Classic pcap writer over libpcap (pcap_open_dead + pcap_dump_open).
#include "terraind/hal/pcap_writer.hpp"

#include <pcap/pcap.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace terraind::hal {
namespace {

constexpr std::size_t kEthBytes = 14;
constexpr std::size_t kIpBytes = 20;
constexpr std::size_t kUdpBytes = 8;

void put16(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8U);
  p[1] = static_cast<std::uint8_t>(v);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24U);
  p[1] = static_cast<std::uint8_t>(v >> 16U);
  p[2] = static_cast<std::uint8_t>(v >> 8U);
  p[3] = static_cast<std::uint8_t>(v);
}

/// RFC 1071 one's-complement sum of 16-bit big-endian words (odd byte padded with zero).
std::uint32_t sum16(const std::uint8_t* p, std::size_t n, std::uint32_t acc) {
  for (std::size_t i = 0; i + 1 < n; i += 2) acc += (static_cast<std::uint32_t>(p[i]) << 8U) | p[i + 1];
  if ((n & 1U) != 0) acc += static_cast<std::uint32_t>(p[n - 1]) << 8U;
  return acc;
}
std::uint16_t fold(std::uint32_t acc) {
  while ((acc >> 16U) != 0) acc = (acc & 0xFFFFU) + (acc >> 16U);
  return static_cast<std::uint16_t>(~acc & 0xFFFFU);
}

/// A locally administered MAC (02:00:a:b:c:d) standing for an IPv4 host; the real MAC is
/// not known from a UDP socket. Broadcast IPv4 maps to the broadcast MAC.
void mac_for(std::uint8_t* p, std::uint32_t ip) {
  if (ip == 0xFFFFFFFFU) {
    std::memset(p, 0xFF, 6);
    return;
  }
  p[0] = 0x02;
  p[1] = 0x00;
  put32(p + 2, ip);
}

}  // namespace

struct PcapWriter::Impl {
  pcap_t* dead = nullptr;
  pcap_dumper_t* dumper = nullptr;
  bool nano = false;
  std::uint16_t ip_id = 0;
  std::uint64_t frames = 0;
  std::uint64_t bytes = 0;
  std::string file;
  std::string error;
  std::array<std::uint8_t, kFrameHeaderBytes + kMaxDatagramBytes> frame{};

  bool check_file() {
    if (dumper == nullptr) return false;
    if (std::ferror(pcap_dump_file(dumper)) != 0) {
      error = "pcap writer: write error on " + file;
      return false;
    }
    return true;
  }
};

PcapWriter::PcapWriter(const std::filesystem::path& file, const PcapWriterConfig& config)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file.string();
  m.nano = config.nanosecond;
  m.dead = pcap_open_dead_with_tstamp_precision(
      DLT_EN10MB, static_cast<int>(config.snaplen),
      config.nanosecond ? PCAP_TSTAMP_PRECISION_NANO : PCAP_TSTAMP_PRECISION_MICRO);
  if (m.dead == nullptr) throw std::runtime_error("pcap writer: pcap_open_dead failed");
  m.dumper = pcap_dump_open(m.dead, m.file.c_str());
  if (m.dumper == nullptr) {
    const std::string why = pcap_geterr(m.dead);
    pcap_close(m.dead);
    m.dead = nullptr;
    throw std::runtime_error("pcap writer: cannot create " + m.file + ": " + why);
  }
}

PcapWriter::~PcapWriter() { (void)close(); }

bool PcapWriter::write(const Datagram& d) {
  Impl& m = *impl_;
  if (m.dumper == nullptr) {
    m.error = "pcap writer: " + m.file + " is closed";
    return false;
  }
  if (d.size > kMaxDatagramBytes) {
    m.error = "pcap writer: datagram longer than kMaxDatagramBytes";
    return false;
  }
  std::uint8_t* f = m.frame.data();
  // Ethernet II: destination MAC, source MAC, EtherType IPv4.
  mac_for(f, d.dst_ip);
  mac_for(f + 6, d.src_ip);
  put16(f + 12, 0x0800);
  // IPv4 (RFC 791): no options, don't-fragment, TTL 64, protocol 17 (UDP).
  std::uint8_t* ip = f + kEthBytes;
  const auto udp_len = static_cast<std::uint32_t>(kUdpBytes + d.size);
  ip[0] = 0x45;
  ip[1] = 0;
  put16(ip + 2, static_cast<std::uint32_t>(kIpBytes) + udp_len);
  put16(ip + 4, m.ip_id++);
  put16(ip + 6, 0x4000);
  ip[8] = 64;
  ip[9] = 17;
  put16(ip + 10, 0);
  put32(ip + 12, d.src_ip);
  put32(ip + 16, d.dst_ip);
  put16(ip + 10, fold(sum16(ip, kIpBytes, 0)));
  // UDP (RFC 768), checksum over the pseudo-header (addresses, protocol, length).
  std::uint8_t* udp = ip + kIpBytes;
  put16(udp, d.src_port);
  put16(udp + 2, d.dst_port);
  put16(udp + 4, udp_len);
  put16(udp + 6, 0);
  std::memcpy(udp + kUdpBytes, d.bytes.data(), d.size);
  std::uint32_t acc = sum16(ip + 12, 8, 0);
  acc += 17U + udp_len;
  acc = sum16(udp, udp_len, acc);
  std::uint16_t ck = fold(acc);
  if (ck == 0) ck = 0xFFFF;  // 0 means "no checksum" in UDP over IPv4
  put16(udp + 6, ck);

  pcap_pkthdr h{};
  const std::int64_t ns = d.arrival_ns > 0 ? d.arrival_ns : 0;
  h.ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000LL);
  const std::int64_t sub = ns % 1'000'000'000LL;
  // With nanosecond precision libpcap stores tv_usec as nanoseconds.
  h.ts.tv_usec = static_cast<suseconds_t>(m.nano ? sub : sub / 1000);
  h.caplen = static_cast<bpf_u_int32>(kFrameHeaderBytes + d.size);
  h.len = h.caplen;
  pcap_dump(reinterpret_cast<u_char*>(m.dumper), &h, f);
  if (!m.check_file()) return false;
  ++m.frames;
  m.bytes += d.size;
  return true;
}

bool PcapWriter::flush() {
  Impl& m = *impl_;
  if (m.dumper == nullptr) return false;
  if (pcap_dump_flush(m.dumper) != 0) {
    m.error = "pcap writer: cannot flush " + m.file;
    return false;
  }
  return m.check_file();
}

bool PcapWriter::close() {
  Impl& m = *impl_;
  bool ok = true;
  if (m.dumper != nullptr) {
    ok = flush();
    pcap_dump_close(m.dumper);
    m.dumper = nullptr;
  }
  if (m.dead != nullptr) {
    pcap_close(m.dead);
    m.dead = nullptr;
  }
  return ok;
}

std::uint64_t PcapWriter::frames() const { return impl_->frames; }
std::uint64_t PcapWriter::payload_bytes() const { return impl_->bytes; }
std::string PcapWriter::error() const { return impl_->error; }

}  // namespace terraind::hal
