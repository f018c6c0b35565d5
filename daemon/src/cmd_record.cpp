// terraind record --config FILE --out FILE.pcap [--set key.path=value ...]
// Writes the sensor's datagrams as the live UDP source receives them (data port and, unless
// lidar.position_port is 0, position port) to a classic pcap file with their arrival
// stamps, until SIGINT or SIGTERM; then prints the counts and exits 0 (DESIGN.md
// "Command line"). The recording replays through `terraind decode` / `replay --pcap`.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "terraind/config/config.hpp"
#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/system.hpp"
#include "terraind/hal/pcap_writer.hpp"
#include "terraind/hal/udp_source.hpp"

namespace terraind::cmd {

namespace {

constexpr std::int64_t kWaitNs = 200'000'000;         // wake at least 5 times a second
constexpr std::int64_t kFlushEveryNs = 1'000'000'000;  // a crash loses at most ~1 s

std::string ip_to_string(std::uint32_t ip) {
  return std::to_string(ip >> 24U) + "." + std::to_string((ip >> 16U) & 0xFFU) + "." +
         std::to_string((ip >> 8U) & 0xFFU) + "." + std::to_string(ip & 0xFFU);
}

}  // namespace

int record(int argc, char** argv) {
  cli::Args args("record",
                 "Record the lidar's UDP datagrams (data and position ports of the config's lidar "
                 "section) to a pcap file until SIGINT or SIGTERM.",
                 {{.name = "config", .required = true, .value_name = "FILE",
                   .help = "configuration (lidar.address, port, position_port, source_address)"},
                  {.name = "out", .required = true, .value_name = "FILE.pcap",
                   .help = "capture file to write (replaced if it exists)"},
                  {.name = "set", .repeatable = true, .value_name = "KEY=VALUE",
                   .help = "override a configuration key, e.g. lidar.port=2368"}});
  if (!args.parse(argc, argv, 2)) return 0;

  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const config::LidarConfig& l = cfg.lidar;

  hal::UdpSourceConfig uc;
  uc.bind_address = l.address;
  uc.data_port = l.port;
  uc.with_position = l.position_port != 0;
  uc.position_port = l.position_port;
  uc.source_address = l.source_address;
  uc.rcvbuf_bytes = l.rcvbuf_bytes;
  uc.reorder_hold_ns = static_cast<std::int64_t>(l.reorder_hold_us) * 1000;

  // SIGINT / SIGTERM only set daemon::g_stop_signal (installed without SA_RESTART, so a
  // signal also ends the source's current wait at once).
  daemon::install_signal_handlers();
  hal::UdpSource src(uc);
  const std::string out_path = args.get("out");
  hal::PcapWriter writer(out_path);
  auto d = std::make_unique<hal::Datagram>();

  std::printf("recording %s data port %u", l.address.c_str(), static_cast<unsigned>(src.data_port()));
  if (uc.with_position) std::printf(", position port %u", static_cast<unsigned>(src.position_port()));
  std::printf(" from %s to %s; receive buffer %d bytes as the kernel reports it (asked %d); "
              "arrival stamps %s\n",
              l.source_address.empty() ? "any sender" : l.source_address.c_str(), out_path.c_str(),
              src.granted_rcvbuf_bytes(), uc.rcvbuf_bytes,
              src.arrival_clock() == hal::ArrivalClock::KernelRealtime
                  ? "kernel (SO_TIMESTAMPNS, CLOCK_REALTIME)"
                  : "user space (CLOCK_REALTIME after recvmsg)");
  if (src.usable_rcvbuf_bytes() < uc.rcvbuf_bytes) {
    std::fprintf(stderr,
                 "terraind record: warning: receive buffer capped at %d bytes, %d requested "
                 "(raise net.core.rmem_max)\n",
                 src.usable_rcvbuf_bytes(), uc.rcvbuf_bytes);
  }
  std::fflush(stdout);

  std::uint64_t data_packets = 0;
  std::uint64_t position_packets = 0;
  std::uint64_t other_sources = 0;  // accepted senders other than the first one seen
  std::uint32_t first_src = 0;
  std::int64_t last_flush_ns = 0;
  int status = 0;
  while (daemon::g_stop_signal.load(std::memory_order_relaxed) == 0) {
    const hal::ReadStatus st = src.next(*d, kWaitNs);
    if (st == hal::ReadStatus::Error) {
      std::cerr << "terraind record: " << src.error() << "\n";
      status = 1;
      break;
    }
    if (st == hal::ReadStatus::Ok) {
      if (!writer.write(*d)) {
        std::cerr << "terraind record: " << writer.error() << "\n";
        status = 1;
        break;
      }
      if (data_packets + position_packets == 0) first_src = d->src_ip;
      if (d->src_ip != first_src) ++other_sources;
      if (uc.with_position && d->dst_port == src.position_port()) {
        ++position_packets;
      } else {
        ++data_packets;
      }
      if (d->arrival_ns - last_flush_ns < kFlushEveryNs) continue;
      last_flush_ns = d->arrival_ns;
    }
    if (!writer.flush()) {
      std::cerr << "terraind record: " << writer.error() << "\n";
      status = 1;
      break;
    }
  }
  if (!writer.close() && status == 0) {
    std::cerr << "terraind record: " << writer.error() << "\n";
    status = 1;
  }

  const auto& s = src.stats();
  const auto& u = src.udp_counters();
  std::printf("written %llu datagrams (data %llu, position %llu, %llu payload bytes) to %s\n",
              static_cast<unsigned long long>(writer.frames()),
              static_cast<unsigned long long>(data_packets),
              static_cast<unsigned long long>(position_packets),
              static_cast<unsigned long long>(writer.payload_bytes()), out_path.c_str());
  std::printf("sender %s%s\n", data_packets + position_packets > 0 ? ip_to_string(first_src).c_str() : "none",
              other_sources > 0 ? (" (and " + std::to_string(other_sources) + " from others)").c_str() : "");
  std::printf(
      "dropped: filtered_source %llu  oversized %llu  kernel_buffer_full %llu  receive_errors %llu\n",
      static_cast<unsigned long long>(s.filtered), static_cast<unsigned long long>(s.oversized),
      static_cast<unsigned long long>(u.kernel_drops),
      static_cast<unsigned long long>(u.receive_errors));
  std::fflush(stdout);
  return status;
}

}  // namespace terraind::cmd
