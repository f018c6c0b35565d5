// Decoding speed on real packets (DESIGN.md budget: at least 50 M points/s on one core).
// Each benchmark decodes the data packets of a real capture in a loop into one preallocated
// DecodedPacket; points_per_second counts the points produced (zero distances excluded).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "terraind/hal/pcap_source.hpp"
#include "terraind/hal/velodyne/calibration.hpp"
#include "terraind/hal/velodyne/decoder.hpp"

namespace {

namespace vd = terraind::hal::velodyne;

struct Capture {
  std::vector<std::vector<std::uint8_t>> packets;
  std::vector<std::int64_t> arrival_ns;
};

Capture load(const std::string& pcap) {
  Capture c;
  terraind::hal::PcapSource src(
      {.file = std::string(TERRAIND_DATA_DIR) + "/velodyne/pcap/" + pcap, .dst_port = 2368});
  auto d = std::make_unique<terraind::hal::Datagram>();
  while (src.next(*d, 0) == terraind::hal::ReadStatus::Ok) {
    c.packets.emplace_back(d->bytes.begin(), d->bytes.begin() + static_cast<std::ptrdiff_t>(d->size));
    c.arrival_ns.push_back(d->arrival_ns);
  }
  return c;
}

void run(benchmark::State& state, const std::string& pcap, const std::string& calib,
         vd::SensorModel model) {
  const Capture cap = load(pcap);
  const auto cal = vd::load_calibration(std::string(TERRAIND_DATA_DIR) + "/velodyne/calibration/" + calib, model);
  vd::PacketDecoder dec(model, cal);
  auto pkt = std::make_unique<terraind::DecodedPacket>();
  std::size_t i = 0;
  std::uint64_t points = 0;
  for (auto _ : state) {
    const auto& p = cap.packets[i];
    (void)dec.decode(p.data(), p.size(), cap.arrival_ns[i], *pkt);
    benchmark::DoNotOptimize(pkt->points.data());
    benchmark::ClobberMemory();
    points += pkt->point_count;
    if (++i == cap.packets.size()) i = 0;
  }
  state.counters["points_per_second"] =
      benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
  state.counters["points_per_packet"] =
      benchmark::Counter(static_cast<double>(points) / static_cast<double>(state.iterations()));
}

void BM_Decode_HDL64E(benchmark::State& s) {
  run(s, "hdl64e-atwall.pcap", "hdl64e-atwall.db.xml", vd::SensorModel::Hdl64e);
}
void BM_Decode_HDL32E(benchmark::State& s) {
  run(s, "hdl32e-monterey.pcap", "HDL-32.db.xml", vd::SensorModel::Hdl32e);
}
void BM_Decode_VLP16(benchmark::State& s) {
  run(s, "vlp16-90deg.pcap", "VLP-16.db.xml", vd::SensorModel::Vlp16);
}

}  // namespace

BENCHMARK(BM_Decode_HDL64E);
BENCHMARK(BM_Decode_HDL32E);
BENCHMARK(BM_Decode_VLP16);
