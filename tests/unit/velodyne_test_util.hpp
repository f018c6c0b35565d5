// Test helpers for the ingestion tests: reading the real captures' payloads, building
// Velodyne packets byte by byte, and writing small pcap files for malformed-input cases.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "terraind/hal/pcap_source.hpp"

// GCC 12 reports false -Wnull-dereference / -Warray-bounds on std::vector element writes
// inlined from these byte builders; the sizes are set right above each write.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#pragma GCC diagnostic ignored "-Warray-bounds"

namespace terraind::test {

struct Payload {
  std::vector<std::uint8_t> bytes;
  std::int64_t arrival_ns = 0;
};

/// Every UDP payload to `port` in capture order.
inline std::vector<Payload> read_payloads(const std::filesystem::path& file,
                                          std::uint16_t port = 2368) {
  hal::PcapSource src({.file = file, .dst_port = port});
  std::vector<Payload> out;
  hal::Datagram d;
  while (src.next(d, 0) == hal::ReadStatus::Ok) {
    out.push_back({std::vector<std::uint8_t>(d.bytes.begin(),
                                             d.bytes.begin() + static_cast<std::ptrdiff_t>(d.size)),
                   d.arrival_ns});
  }
  return out;
}

inline void put_le16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFF);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_le32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}

/// A 1206-byte data packet built field by field (all distances zero to start with).
struct PacketBuilder {
  std::array<std::uint8_t, 1206> b{};
  PacketBuilder& block(std::size_t i, std::uint16_t id, std::uint16_t azimuth_cdeg) {
    put_le16(&b[i * 100], id);
    put_le16(&b[i * 100 + 2], azimuth_cdeg);
    return *this;
  }
  PacketBuilder& ret(std::size_t blk, std::size_t k, std::uint16_t raw, std::uint8_t intensity) {
    put_le16(&b[blk * 100 + 4 + 3 * k], raw);
    b[blk * 100 + 6 + 3 * k] = intensity;
    return *this;
  }
  PacketBuilder& trailer(std::uint32_t gps_us, std::uint8_t b1204, std::uint8_t b1205) {
    put_le32(&b[1200], gps_us);
    b[1204] = b1204;
    b[1205] = b1205;
    return *this;
  }
};

/// Bytes of a classic pcap file (microsecond timestamps).
struct PcapWriter {
  std::vector<std::uint8_t> bytes;
  explicit PcapWriter(std::uint32_t linktype, std::uint32_t snaplen = 65535) {
    le32(0xA1B2C3D4);
    le16(2);
    le16(4);
    le32(0);
    le32(0);
    le32(snaplen);
    le32(linktype);
  }
  void le16(std::uint16_t v) {
    bytes.push_back(static_cast<std::uint8_t>(v & 0xFF));
    bytes.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  void le32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF));
  }
  void record(const std::vector<std::uint8_t>& frame, std::uint32_t sec, std::uint32_t usec,
              std::size_t orig_len = 0) {
    le32(sec);
    le32(usec);
    le32(static_cast<std::uint32_t>(frame.size()));
    le32(static_cast<std::uint32_t>(orig_len ? orig_len : frame.size()));
    bytes.insert(bytes.end(), frame.begin(), frame.end());
  }
  void save(const std::filesystem::path& p) const {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
};

/// IPv4 + UDP headers (checksums zero) around `payload`.
inline std::vector<std::uint8_t> ipv4_udp(const std::vector<std::uint8_t>& payload,
                                          std::uint16_t dst_port, std::uint16_t frag = 0) {
  std::vector<std::uint8_t> v(28 + payload.size());
  if (!payload.empty()) std::memcpy(v.data() + 28, payload.data(), payload.size());
  const auto total = static_cast<std::uint16_t>(28 + payload.size());
  v[0] = 0x45;
  v[2] = static_cast<std::uint8_t>(total >> 8);
  v[3] = static_cast<std::uint8_t>(total & 0xFF);
  v[6] = static_cast<std::uint8_t>(frag >> 8);
  v[7] = static_cast<std::uint8_t>(frag & 0xFF);
  v[8] = 64;
  v[9] = 17;
  v[12] = 192; v[13] = 168; v[14] = 1; v[15] = 201;  // source 192.168.1.201 (Velodyne default)
  v[16] = 255; v[17] = 255; v[18] = 255; v[19] = 255;
  v[20] = 0x09; v[21] = 0x40;  // source port 2368
  v[22] = static_cast<std::uint8_t>(dst_port >> 8);
  v[23] = static_cast<std::uint8_t>(dst_port & 0xFF);
  const auto ulen = static_cast<std::uint16_t>(8 + payload.size());
  v[24] = static_cast<std::uint8_t>(ulen >> 8);
  v[25] = static_cast<std::uint8_t>(ulen & 0xFF);
  return v;
}

inline std::vector<std::uint8_t> ethernet(const std::vector<std::uint8_t>& ip,
                                          std::uint16_t ethertype = 0x0800, bool vlan = false) {
  const std::size_t head = vlan ? 18 : 14;
  std::vector<std::uint8_t> f(head + ip.size(), 0xFF);
  if (vlan) {
    f[12] = 0x81; f[13] = 0x00; f[14] = 0x00; f[15] = 0x05;
  }
  f[head - 2] = static_cast<std::uint8_t>(ethertype >> 8);
  f[head - 1] = static_cast<std::uint8_t>(ethertype & 0xFF);
  if (!ip.empty()) std::memcpy(f.data() + head, ip.data(), ip.size());
  return f;
}

inline std::filesystem::path temp_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "terraind-ingest-tests";
  std::filesystem::create_directories(dir);
  return dir / name;
}

}  // namespace terraind::test

#pragma GCC diagnostic pop
