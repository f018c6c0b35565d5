// Sensor sources: NMEA and position packet parsing, KITTI scan reading, live UDP receive.
// Real inputs from ../shared/data; counters give the rate per second.
#include <benchmark/benchmark.h>

#include <fstream>
#include <string>
#include <vector>

#include "terraind/hal/nmea.hpp"
#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/scan_folder_source.hpp"
#include "terraind/hal/udp_source.hpp"
#include "terraind/hal/velodyne_position.hpp"
#include "../unit/udp_test_sender.hpp"

namespace {

namespace nmea = terraind::hal::nmea;

/// Every sentence line of a gpsd log (comments skipped).
std::vector<std::string> log_sentences(const std::string& name) {
  std::ifstream in(std::string(TERRAIND_DATA_DIR) + "/gnss-nmea/" + name);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (!l.empty() && l[0] != '#') out.push_back(l);
  }
  return out;
}

void BM_Nmea_ParseLog(benchmark::State& state) {
  const auto lines = log_sentences("telit-he910.log");
  nmea::Sentence s;
  std::size_t n = 0;
  for (auto _ : state) {
    for (const auto& l : lines) {
      benchmark::DoNotOptimize(
          nmea::parse_sentence(reinterpret_cast<const std::uint8_t*>(l.data()), l.size(), s));
    }
    n += lines.size();
  }
  state.counters["sentences_per_second"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Nmea_ParseLog);

void BM_Position_ParseHdl32e(benchmark::State& state) {
  terraind::hal::PcapSource src(
      {.file = std::string(TERRAIND_DATA_DIR) + "/velodyne/pcap/hdl32e-monterey.pcap", .dst_port = 8308});
  std::vector<std::vector<std::uint8_t>> packets;
  terraind::hal::Datagram d;
  while (src.next(d, 0) == terraind::hal::ReadStatus::Ok) {
    packets.emplace_back(d.bytes.begin(), d.bytes.begin() + static_cast<std::ptrdiff_t>(d.size));
  }
  terraind::hal::PositionPacket p;
  std::size_t n = 0;
  for (auto _ : state) {
    for (const auto& b : packets) {
      benchmark::DoNotOptimize(terraind::hal::parse_position_packet(b.data(), b.size(), p));
    }
    n += packets.size();
  }
  state.counters["packets_per_second"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Position_ParseHdl32e);

/// Reading KITTI scans (page cache warm) into one preallocated point vector.
void BM_ScanFolder_ReadKitti(benchmark::State& state) {
  terraind::hal::ScanFolderSource src({.path = std::string(TERRAIND_DATA_DIR) + "/kitti-odometry-00"});
  std::vector<terraind::Point> pts;
  pts.reserve(src.max_points());
  std::size_t points = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    if (src.read(i, pts) != terraind::hal::ScanReadStatus::Ok) state.SkipWithError(src.error().c_str());
    points += pts.size();
    i = (i + 1) % src.size();
  }
  state.counters["points_per_second"] =
      benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScanFolder_ReadKitti)->Unit(benchmark::kMillisecond);

/// Live receive over loopback: batches of 64 real data packets sent, then received.
void BM_UdpSource_Loopback(benchmark::State& state) {
  terraind::hal::UdpSourceConfig c;
  c.bind_address = "127.0.0.1";
  c.data_port = 0;
  terraind::hal::UdpSource src(c);
  terraind::test::LoopbackSender tx;
  std::vector<std::uint8_t> pkt(1206, 0x5A);
  terraind::hal::Datagram d;
  std::size_t n = 0;
  for (auto _ : state) {
    for (int k = 0; k < 64; ++k) tx.send(src.data_port(), pkt.data(), pkt.size());
    for (int k = 0; k < 64; ++k) {
      if (src.next(d, 1'000'000'000) != terraind::hal::ReadStatus::Ok) state.SkipWithError("lost");
    }
    n += 64;
  }
  state.counters["datagrams_per_second"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_UdpSource_Loopback);

}  // namespace
