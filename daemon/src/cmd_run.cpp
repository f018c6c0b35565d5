// terraind run: the daemon. Threads (DESIGN.md "Threads and buffers"):
//   rx          Boost.Asio io_context on the lidar UDP socket; stamps every datagram on arrival
//               (CLOCK_MONOTONIC) straight into a slot of the packet ring; full ring: the
//               newest datagram is dropped and counted; never waits on anything else.
//   perception  pops packets, runs the Perception pipeline; sleeps on a futex when idle.
//   main        after start-up becomes the telemetry / supervisor thread (telemetry.hpp).
// READY=1 goes out once every buffer is allocated and all three threads run; STOPPING=1 on
// SIGTERM/SIGINT, then rx stops, perception drains the ring, exit 0.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <linux/futex.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <utility>  // Boost 1.74 Asio uses std::exchange without including it
#include <boost/asio.hpp>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <latch>
#include <thread>

#include "terraind/config/config.hpp"
#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/metrics_text.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/runtime.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/daemon/system.hpp"
#include "terraind/daemon/telemetry.hpp"
#include "terraind/pipeline/spsc_ring.hpp"

#include <spdlog/spdlog.h>

namespace terraind::cmd {

namespace {

namespace asio = boost::asio;
using daemon::Perception;
using PacketRing = SpscRing<hal::Datagram>;

/// The perception thread sleeps on a futex when the ring is empty; rx wakes it only when it
/// sleeps (the `sleeping` flag), so a busy pipeline costs rx no system call per datagram.
/// std::atomic::wait has no timeout, and the perception thread must wake every command period
/// to keep stop frames flowing when scans stop.
struct Wakeup {
  std::atomic<std::uint32_t> seq{0};
  std::atomic<bool> sleeping{false};
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));

  void notify() {
    seq.fetch_add(1, std::memory_order_seq_cst);
    if (sleeping.load(std::memory_order_seq_cst)) wake();
  }
  void wake() {
    ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&seq), FUTEX_WAKE_PRIVATE, 1, nullptr,
              nullptr, 0);
  }
  /// Sleeps while seq == seen, at most until `deadline_mono_ns`.
  void wait(std::uint32_t seen, std::int64_t deadline_mono_ns) {
    sleeping.store(true, std::memory_order_seq_cst);
    if (seq.load(std::memory_order_seq_cst) == seen) {
      std::int64_t left = deadline_mono_ns - monotonic_ns();
      if (left < 0) left = 0;
      timespec ts{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
      ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&seq), FUTEX_WAIT_PRIVATE, seen, &ts,
                nullptr, 0);
    }
    sleeping.store(false, std::memory_order_relaxed);
  }
};

/// Receives lidar datagrams into the packet ring.
class RxThread {
 public:
  RxThread(const config::Config& cfg, PacketRing& ring, PipelineMetrics& m, RtLog& log,
           Wakeup& wake)
      : ring_(ring), m_(m), log_(log), wake_(wake), sock_(io_) {
    const auto& l = cfg.lidar;
    asio::ip::udp::endpoint ep;
    try {
      ep = asio::ip::udp::endpoint(asio::ip::make_address(l.address), l.port);
      sock_.open(ep.protocol());
      sock_.set_option(asio::socket_base::reuse_address(true));
      sock_.set_option(asio::socket_base::receive_buffer_size(l.rcvbuf_bytes));
      sock_.bind(ep);
      sock_.non_blocking(true);
    } catch (const std::exception& e) {
      throw std::runtime_error("lidar.address/lidar.port " + l.address + ":" +
                               std::to_string(l.port) + ": cannot bind: " + e.what());
    }
    asio::socket_base::receive_buffer_size got;
    sock_.get_option(got);
    rcvbuf_bytes_ = got.value();
    if (!l.source_address.empty()) {
      in_addr a{};
      if (inet_pton(AF_INET, l.source_address.c_str(), &a) != 1) {
        throw std::runtime_error("lidar.source_address '" + l.source_address +
                                 "' is not an IPv4 address");
      }
      source_filter_ = ntohl(a.s_addr);
    }
    port_ = sock_.local_endpoint().port();
  }

  [[nodiscard]] int rcvbuf_bytes() const { return rcvbuf_bytes_; }
  [[nodiscard]] std::uint16_t port() const { return port_; }

  void run() {
    wait();
    io_.run();
  }
  void stop() { io_.stop(); }  // thread-safe

 private:
  void wait() {
    sock_.async_wait(asio::socket_base::wait_read, [this](const boost::system::error_code& ec) {
      if (ec) return;
      drain();
      wait();
    });
  }

  // Reads every datagram the socket holds, each straight into a ring slot.
  void drain() {
    for (;;) {
      hal::Datagram* slot = ring_.try_claim();
      hal::Datagram& d = slot != nullptr ? *slot : scratch_;
      sockaddr_in src{};
      iovec iov{d.bytes.data(), d.bytes.size()};
      msghdr msg{};
      msg.msg_name = &src;
      msg.msg_namelen = sizeof src;
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      // MSG_TRUNC: the return value is the datagram's real length, so oversize shows.
      const ssize_t n = ::recvmsg(sock_.native_handle(), &msg, MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        if (slot != nullptr) ring_.unclaim();
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
          log_.log(LogLevel::Error, "lidar socket: %s", std::strerror(errno));
        }
        return;
      }
      const std::int64_t now = monotonic_ns();
      m_.packets_received.add();
      const auto len = static_cast<std::size_t>(n);
      if (len > d.bytes.size()) {
        if (slot != nullptr) ring_.unclaim();
        m_.dropped(DropReason::Oversized).add();
        continue;
      }
      if (source_filter_ != 0 && ntohl(src.sin_addr.s_addr) != source_filter_) {
        if (slot != nullptr) ring_.unclaim();
        m_.dropped(DropReason::NotLidar).add();
        continue;
      }
      if (slot == nullptr) {
        // Ring full: the newest datagram is dropped (perception is behind).
        m_.dropped(DropReason::RingFull).add();
        continue;
      }
      d.size = len;
      d.arrival_ns = now;
      d.src_ip = ntohl(src.sin_addr.s_addr);
      d.src_port = ntohs(src.sin_port);
      d.dst_port = port_;
      ring_.publish();
      wake_.notify();
    }
  }

  PacketRing& ring_;
  PipelineMetrics& m_;
  RtLog& log_;
  Wakeup& wake_;
  asio::io_context io_{1};
  asio::ip::udp::socket sock_;
  hal::Datagram scratch_;
  std::uint32_t source_filter_ = 0;
  std::uint16_t port_ = 0;
  int rcvbuf_bytes_ = 0;
};

}  // namespace

int run(int argc, char** argv) {
  cli::Args args("run", "Run the daemon on live sensors.",
                 {{.name = "config", .required = true, .value_name = "FILE",
                   .help = "configuration file (YAML)"},
                  {.name = "set", .repeatable = true, .value_name = "KEY=VALUE",
                   .help = "override a configuration key, e.g. --set lidar.port=2368"},
                  {.name = "check-config", .takes_value = false,
                   .help = "validate the configuration and exit"}});
  if (!args.parse(argc, argv, 2)) return 0;
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  if (args.has("check-config")) {
    std::cout << cfg.file.string() << ": configuration valid\n";
    return 0;
  }
  auto logger = daemon::make_logger(cfg.log);
  daemon::install_signal_handlers();
  const daemon::Notifier notifier;

  // ---- start-up tier: everything allocated and bound before READY=1 ----
  if (cfg.threads.mlockall) {
    if (const std::string e = daemon::lock_memory(); !e.empty()) logger->warn("{}", e);
    else logger->info("memory locked (mlockall)");
  }
  daemon::StageOptions so;
  so.seed = cfg.mrf.seed;
  daemon::Stages stages = daemon::make_stages(cfg, so);
  daemon::log_stages(*logger, stages);

  PipelineMetrics metrics;
  const LogLevel lvl = daemon::rt_level(cfg.log.level);
  RtLog rx_log(static_cast<std::size_t>(cfg.log.ring_slots), lvl);
  RtLog perception_log(static_cast<std::size_t>(cfg.log.ring_slots), lvl);
  PacketRing ring(static_cast<std::size_t>(cfg.pipeline.packet_ring_slots));
  TripleBuffer<daemon::GridSnapshot> grids(Perception::snapshot_prototype(cfg, stages));
  Perception perception(cfg, std::move(stages), metrics, perception_log, &grids);
  Wakeup wake;
  std::atomic<bool> perception_stop{false};
  RxThread rx(cfg, ring, metrics, rx_log, wake);
  if (rx.rcvbuf_bytes() < cfg.lidar.rcvbuf_bytes) {
    logger->warn("lidar socket receive buffer is {} bytes, {} requested (raise net.core.rmem_max)",
                 rx.rcvbuf_bytes(), cfg.lidar.rcvbuf_bytes);
  }

  daemon::TelemetryInputs ti;
  ti.metrics = &metrics;
  ti.stages = &perception.stages();
  ti.logs = {&rx_log, &perception_log};
  ti.grids = &grids;
  ti.rings = [&] {
    return std::vector<daemon::RingFill>{{"packets", ring.fill_ratio()},
                                         {"log_rx", rx_log.fill_ratio()},
                                         {"log_perception", perception_log.fill_ratio()}};
  };
  ti.logger = logger;
  ti.notifier = &notifier;
  ti.render_png = daemon::grid_png_renderer();
  daemon::Telemetry telemetry(cfg, std::move(ti));

  // Each thread reports its real-time settings once and counts down when it runs.
  std::latch running(2);
  std::string rx_rt, perception_rt;
  std::thread rx_thread([&] {
    rx_rt = daemon::apply_thread_settings("terraind-rx", cfg.threads.rx_priority,
                                          cfg.threads.rx_cpus).message;
    running.count_down();
    rx.run();
  });
  std::thread perception_thread([&] {
    perception_rt = daemon::apply_thread_settings("terraind-perc", cfg.threads.perception_priority,
                                                  cfg.threads.perception_cpus).message;
    running.count_down();
    for (;;) {
      const std::uint32_t seen = wake.seq.load(std::memory_order_acquire);
      while (hal::Datagram* d = ring.front()) {
        perception.on_packet(*d, d->arrival_ns, ring.size() - 1);
        ring.pop();
      }
      if (perception_stop.load(std::memory_order_acquire)) break;
      // Between scans: stop / hold frames every command period (never silence on the bus).
      const std::int64_t next = perception.idle(monotonic_ns());
      wake.wait(seen, next);
    }
    perception.shutdown(monotonic_ns());
  });
  running.wait();
  if (!rx_rt.empty()) logger->warn("rx thread: {}", rx_rt);
  if (!perception_rt.empty()) logger->warn("perception thread: {}", perception_rt);
  logger->info("ready: lidar on {}:{}, status on {}, grids to {}, deadline {} ms", cfg.lidar.address,
               rx.port(), cfg.status.address.empty() ? "(off)" : cfg.status.address,
               cfg.status.grid_publish_address.empty() ? "(off)" : cfg.status.grid_publish_address,
               cfg.pipeline.deadline_ms);
  notifier.ready();

  telemetry.run([&] {
    notifier.stopping();
    rx.stop();
  });
  rx_thread.join();
  perception_stop.store(true, std::memory_order_release);
  wake.seq.fetch_add(1, std::memory_order_seq_cst);
  wake.wake();
  perception_thread.join();
  telemetry.drain_logs();
  logger->info("stopped: {} packets received, {} decoded, {} dropped; {} scans, {} dropped; "
               "{} commands; {} deadline misses",
               metrics.packets_received.get(), metrics.packets_decoded.get(),
               metrics.dropped_total(), metrics.scans_total.get(), metrics.scans_dropped.get(),
               metrics.commands_total.get(), metrics.stage(Stage::EndToEnd).misses.get());
  logger->flush();
  spdlog::shutdown();
  return 0;
}

}  // namespace terraind::cmd
