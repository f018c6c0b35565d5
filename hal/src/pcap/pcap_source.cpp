// pcap / pcapng replay with libpcap. libpcap only reads records; every header above the
// link layer is parsed here by hand, each length checked against the captured bytes.
#include "terraind/hal/pcap_source.hpp"
#include "../byte_order.hpp"

#include <pcap/pcap.h>

#include <cstring>
#include <stdexcept>

namespace terraind::hal {

namespace {

using bytes::be16;
using bytes::be32;

constexpr std::uint16_t kEtherIpv4 = 0x0800;
constexpr std::uint16_t kEtherVlan = 0x8100;
constexpr std::uint16_t kEtherQinQ = 0x88A8;
constexpr std::uint8_t kIpProtoUdp = 17;
constexpr int kDltLinuxSll2 = 276;  // DLT_LINUX_SLL2, not in every libpcap's headers

const char* link_name(int dlt) {
  const char* n = pcap_datalink_val_to_name(dlt);
  return n != nullptr ? n : "unknown";
}

}  // namespace

FrameStatus parse_udp_frame(const std::uint8_t* frame, std::size_t size, LinkType link,
                            UdpView& out) {
  out = UdpView{};
  if (frame == nullptr) return FrameStatus::Malformed;
  std::size_t off = 0;
  std::uint16_t proto = 0;
  switch (link) {
    case LinkType::Ethernet: {
      if (size < 14) return FrameStatus::Malformed;
      proto = be16(frame + 12);
      off = 14;
      for (int tags = 0; tags < 2 && (proto == kEtherVlan || proto == kEtherQinQ); ++tags) {
        if (size < off + 4) return FrameStatus::Malformed;
        proto = be16(frame + off + 2);
        off += 4;
      }
      break;
    }
    case LinkType::LinuxSll:
      // packet type, ARPHRD type, address length, 8 address bytes, protocol
      if (size < 16) return FrameStatus::Malformed;
      proto = be16(frame + 14);
      off = 16;
      break;
    case LinkType::LinuxSll2:
      // protocol, reserved, interface index, ARPHRD type, packet type, address length, address
      if (size < 20) return FrameStatus::Malformed;
      proto = be16(frame);
      off = 20;
      break;
  }
  if (proto != kEtherIpv4) return FrameStatus::NotIpv4Udp;
  if (size < off + 20) return FrameStatus::Malformed;
  const std::uint8_t* ip = frame + off;
  if ((ip[0] >> 4) != 4) return FrameStatus::Malformed;
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  std::size_t total = be16(ip + 2);
  if (ihl < 20 || total < ihl || off + ihl > size) return FrameStatus::Malformed;
  if (off + total > size) {
    // Some VLP-16 firmware sends position packets whose IPv4 total length (1234) exceeds
    // the datagram (554 bytes on the wire). Accept the frame when the UDP header's own
    // length fits the bytes present, and flag it; otherwise it is cut short or corrupt.
    if (off + ihl + 8 > size) return FrameStatus::Malformed;
    const std::size_t udp_len = be16(ip + ihl + 4);
    if (udp_len < 8 || off + ihl + udp_len > size) return FrameStatus::Malformed;
    total = ihl + udp_len;
    out.ip_length_mismatch = true;
  }
  const std::uint16_t frag = be16(ip + 6);
  if ((frag & 0x2000) != 0 || (frag & 0x1FFF) != 0) return FrameStatus::Fragment;
  if (ip[9] != kIpProtoUdp) return FrameStatus::NotIpv4Udp;
  if (total < ihl + 8) return FrameStatus::Malformed;
  const std::uint8_t* udp = ip + ihl;
  const std::size_t udp_len = be16(udp + 4);
  if (udp_len < 8 || udp_len > total - ihl) return FrameStatus::Malformed;
  out.src_ip = be32(ip + 12);
  out.dst_ip = be32(ip + 16);
  out.src_port = be16(udp);
  out.dst_port = be16(udp + 2);
  out.payload_offset = off + ihl + 8;
  out.payload_size = udp_len - 8;
  return FrameStatus::Udp;
}

struct PcapSource::Impl {
  pcap_t* pcap = nullptr;
  PcapSourceConfig cfg;
  LinkType link = LinkType::Ethernet;
  int dlt = 0;
  SourceStats stats;
  std::string error;
  std::string warning;
  bool done = false;

  ~Impl() {
    if (pcap != nullptr) pcap_close(pcap);
  }
};

PcapSource::PcapSource(const PcapSourceConfig& cfg) : impl_(std::make_unique<Impl>()) {
  impl_->cfg = cfg;
  const std::string name = cfg.file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(cfg.file, ec)) {
    throw std::runtime_error("capture " + name + ": no such file");
  }
  char errbuf[PCAP_ERRBUF_SIZE] = {};
  impl_->pcap = pcap_open_offline_with_tstamp_precision(name.c_str(), PCAP_TSTAMP_PRECISION_NANO,
                                                         errbuf);
  if (impl_->pcap == nullptr) {
    throw std::runtime_error("capture " + name + ": not a readable pcap/pcapng file (" +
                             std::string(errbuf) + ")");
  }
  impl_->dlt = pcap_datalink(impl_->pcap);
  if (impl_->dlt == DLT_EN10MB) {
    impl_->link = LinkType::Ethernet;
  } else if (impl_->dlt == DLT_LINUX_SLL) {
    impl_->link = LinkType::LinuxSll;
  } else if (impl_->dlt == kDltLinuxSll2) {
    impl_->link = LinkType::LinuxSll2;
  } else {
    throw std::runtime_error("capture " + name + ": link type " + std::to_string(impl_->dlt) +
                             " (" + link_name(impl_->dlt) +
                             ") is not supported; expected Ethernet (EN10MB) or Linux cooked "
                             "(LINUX_SLL, LINUX_SLL2)");
  }
}

PcapSource::~PcapSource() = default;

ReadStatus PcapSource::next(Datagram& out, std::int64_t /*timeout_ns*/) {
  Impl& s = *impl_;
  if (s.done) return s.error.empty() ? ReadStatus::End : ReadStatus::Error;
  for (;;) {
    pcap_pkthdr* hdr = nullptr;
    const u_char* bytes = nullptr;
    const int rc = pcap_next_ex(s.pcap, &hdr, &bytes);
    if (rc == PCAP_ERROR_BREAK) {
      s.done = true;
      return ReadStatus::End;
    }
    if (rc != 1) {
      const std::string msg = pcap_geterr(s.pcap);
      s.done = true;
      // libpcap reports a file cut mid-record as an error at the end ("truncated dump file;
      // tried to read N captured bytes, only got M"): the capture stopped, the data before
      // it is good. Count and tell it; anything else is a real read error.
      if (msg.find("truncated") != std::string::npos) {
        ++s.stats.truncated_records;
        s.warning = "capture " + s.cfg.file.string() + " ends in a truncated record (" + msg + ")";
        return ReadStatus::End;
      }
      s.error = "capture " + s.cfg.file.string() + ": read error: " + msg;
      return ReadStatus::Error;
    }
    const std::size_t caplen = hdr->caplen;
    UdpView v;
    const FrameStatus st = parse_udp_frame(bytes, caplen, s.link, v);
    if (st != FrameStatus::Udp) {
      if (st == FrameStatus::NotIpv4Udp) {
        ++s.stats.non_udp;
      } else if (st == FrameStatus::Fragment) {
        ++s.stats.ip_fragments;
      } else if (caplen < hdr->len) {
        ++s.stats.snapped_records;  // the headers say more than was captured
      } else {
        ++s.stats.malformed;
      }
      continue;
    }
    if (s.cfg.dst_port != 0 && v.dst_port != s.cfg.dst_port &&
        (s.cfg.also_port == 0 || v.dst_port != s.cfg.also_port)) {
      ++s.stats.filtered;
      continue;
    }
    if (v.ip_length_mismatch) ++s.stats.ip_length_mismatch;
    if (v.payload_size > kMaxDatagramBytes) {
      ++s.stats.oversized;
      continue;
    }
    std::memcpy(out.bytes.data(), bytes + v.payload_offset, v.payload_size);
    out.size = v.payload_size;
    // Nanosecond precision was requested at open: tv_usec holds nanoseconds.
    out.arrival_ns = static_cast<std::int64_t>(hdr->ts.tv_sec) * 1'000'000'000LL +
                     static_cast<std::int64_t>(hdr->ts.tv_usec);
    out.src_ip = v.src_ip;
    out.dst_ip = v.dst_ip;
    out.src_port = v.src_port;
    out.dst_port = v.dst_port;
    ++s.stats.datagrams;
    return ReadStatus::Ok;
  }
}

const SourceStats& PcapSource::stats() const { return impl_->stats; }
std::string PcapSource::error() const { return impl_->error; }
std::string PcapSource::warning() const { return impl_->warning; }
int PcapSource::link_type() const { return impl_->dlt; }

}  // namespace terraind::hal
