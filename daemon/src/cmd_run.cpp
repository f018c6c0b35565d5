// terraind run: the daemon. Threads (DESIGN.md "Threads and buffers"):
//   rx          the lidar UdpSource (Boost.Asio sockets, recvmsg, kernel arrival stamps) read
//               straight into a slot of the packet ring, stamps moved onto CLOCK_MONOTONIC;
//               full ring: the newest datagram is dropped and counted; never waits on anything
//               but the socket.
//   perception  pops packets, runs the Perception pipeline; sleeps on a futex when idle.
//   main        after start-up becomes the telemetry / supervisor thread (telemetry.hpp).
// READY=1 goes out once every buffer is allocated and all three threads run; STOPPING=1 on
// SIGTERM/SIGINT, then rx stops, perception drains the ring, exit 0.
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <latch>
#include <mutex>
#include <thread>

#include "terraind/config/config.hpp"
#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/metrics_text.hpp"
#include "terraind/daemon/nav_readers.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/runtime.hpp"
#include "terraind/daemon/stage_factory.hpp"
#include "terraind/daemon/system.hpp"
#include "terraind/daemon/telemetry.hpp"
#include "terraind/hal/serial_port.hpp"
#include "terraind/hal/udp_source.hpp"
#include "terraind/pipeline/spsc_ring.hpp"

#include <spdlog/spdlog.h>

namespace terraind::cmd {

namespace {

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

/// Receives lidar datagrams into the packet ring through the UdpSource (hal/udp_source.hpp:
/// kernel arrival stamps, source filter, truncation and kernel-drop counting), straight into a
/// claimed ring slot: no copy. The source's stamp (CLOCK_REALTIME, from the kernel) is moved
/// onto CLOCK_MONOTONIC, the clock of the deadlines, keeping the time the datagram waited in the
/// socket buffer.
class RxThread {
 public:
  RxThread(const config::Config& cfg, PacketRing& ring, PipelineMetrics& m, RtLog& log,
           Wakeup& wake)
      : ring_(ring), m_(m), log_(log), wake_(wake), udp_(udp_config(cfg)) {}

  [[nodiscard]] int rcvbuf_bytes() const { return udp_.usable_rcvbuf_bytes(); }
  [[nodiscard]] std::uint16_t port() const { return udp_.data_port(); }
  [[nodiscard]] bool kernel_stamps() const {
    return udp_.arrival_clock() == hal::ArrivalClock::KernelRealtime;
  }

  void run() {
    // Wakes at least every 50 ms to see stop(); otherwise sleeps in the source's ppoll.
    constexpr std::int64_t kPollNs = 50'000'000;
    while (!stop_.load(std::memory_order_relaxed)) {
      hal::Datagram* slot = ring_.try_claim();
      hal::Datagram& d = slot != nullptr ? *slot : scratch_;
      const hal::ReadStatus st = udp_.next(d, kPollNs);
      account_source_drops();
      if (st != hal::ReadStatus::Ok) {
        if (slot != nullptr) ring_.unclaim();
        if (st == hal::ReadStatus::Error) {
          // Said on the first failure and every 100th after it; counted every time. A failing
          // socket fails again at once: without the pause this thread, SCHED_FIFO where
          // permitted, would spin on its core. The socket buffer (lidar.rcvbuf_bytes, seconds of
          // packets) holds what arrives meanwhile.
          if (m_.socket_errors.get() % 100 == 0) {
            log_.log(LogLevel::Error, "lidar socket: %s", udp_.error().c_str());
          }
          m_.socket_errors.add();
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        continue;
      }
      const std::int64_t mono = monotonic_ns();
      const std::int64_t waited = realtime_ns() - d.arrival_ns;  // time in the socket buffer
      m_.packets_received.add();
      if (slot == nullptr) {
        // Ring full: the newest datagram is dropped (perception is behind).
        m_.dropped(DropReason::RingFull).add();
        continue;
      }
      d.arrival_ns = mono - (waited > 0 && waited < 1'000'000'000 ? waited : 0);
      ring_.publish();
      wake_.notify();
    }
  }
  void stop() { stop_.store(true, std::memory_order_relaxed); }  // any thread

 private:
  static hal::UdpSourceConfig udp_config(const config::Config& cfg) {
    hal::UdpSourceConfig u;
    u.bind_address = cfg.lidar.address;
    u.data_port = cfg.lidar.port;
    u.with_position = cfg.egomotion.lidar_gps && cfg.egomotion.source == "icp";  // the lidar's own GPS
    u.position_port = cfg.lidar.position_port;
    u.source_address = cfg.lidar.source_address;
    u.rcvbuf_bytes = cfg.lidar.rcvbuf_bytes;
    // With the position port, a lone datagram waits up to the hold for an earlier one on the
    // other socket (so a fix is not queued behind the scan it precedes); 0 turns it off.
    u.reorder_hold_ns = static_cast<std::int64_t>(cfg.lidar.reorder_hold_us) * 1000;
    u.kernel_timestamps = true;
    return u;
  }
  static std::int64_t realtime_ns() {
    timespec ts{};
    ::clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  }
  // Datagrams the source received but did not hand out (other sender, too long) are received
  // and dropped here too, so that received = decoded + dropped by reason holds.
  void account_source_drops() {
    const hal::SourceStats& s = udp_.stats();
    if (s.filtered != filtered_) {
      m_.packets_received.add(s.filtered - filtered_);
      m_.dropped(DropReason::OtherSender).add(s.filtered - filtered_);
      filtered_ = s.filtered;
    }
    if (s.oversized != oversized_) {
      m_.packets_received.add(s.oversized - oversized_);
      m_.dropped(DropReason::Oversized).add(s.oversized - oversized_);
      oversized_ = s.oversized;
    }
    m_.kernel_drops.set(udp_.udp_counters().kernel_drops);
  }

  PacketRing& ring_;
  PipelineMetrics& m_;
  RtLog& log_;
  Wakeup& wake_;
  hal::UdpSource udp_;
  hal::Datagram scratch_;
  std::atomic<bool> stop_{false};
  std::uint64_t filtered_ = 0;
  std::uint64_t oversized_ = 0;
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
  // The EKF's serial inputs (egomotion.imu / egomotion.gps): ports opened here, so a missing
  // device stops the start-up with its name (unless it is not `required`: then its reader
  // opens it once it appears); their rings go to the egomotion thread.
  struct NavInput {
    NavSensor which;
    std::unique_ptr<hal::SerialPort> port;
    std::unique_ptr<daemon::NavRing> ring;
    std::unique_ptr<RtLog> log;
  };
  std::vector<NavInput> nav;
  const LogLevel lvl = daemon::rt_level(cfg.log.level);
  const auto open_nav = [&](NavSensor which, const std::string& device, int baud, bool required) {
    if (device.empty()) return;
    if (cfg.egomotion.source != "icp") {
      logger->warn("egomotion.{}.device {} not opened: egomotion.source is {}", nav_sensor_name(which), device,
                   cfg.egomotion.source);
      return;
    }
    hal::TtyConfig t;
    t.device = device;
    t.baud = baud;
    t.must_open = required;
    auto port = std::make_unique<hal::TtySerialPort>(t);
    if (!port->is_open()) {
      logger->warn("egomotion.{}.device: {}; starting without it ({}.required is false): it is opened once "
                   "it appears",
                   nav_sensor_name(which), port->error(), nav_sensor_name(which));
    }
    nav.push_back({which, std::move(port),
                   std::make_unique<daemon::NavRing>(static_cast<std::size_t>(cfg.egomotion.ring_slots)),
                   std::make_unique<RtLog>(static_cast<std::size_t>(cfg.log.ring_slots), lvl)});
  };
  open_nav(NavSensor::Imu, cfg.egomotion.imu.device, cfg.egomotion.imu.baud, cfg.egomotion.imu.required);
  open_nav(NavSensor::Gps, cfg.egomotion.gps.device, cfg.egomotion.gps.baud, cfg.egomotion.gps.required);

  // The perception thread's navigation inputs (egomotion.lidar_gps: the position packets;
  // egomotion.radar_pulses_per_m: the ground-speed pulses), into a ring of their own.
  std::unique_ptr<daemon::NavRing> perception_nav_ring;
  if ((cfg.egomotion.lidar_gps || cfg.egomotion.radar_pulses_per_m > 0.0) && cfg.egomotion.source == "icp") {
    perception_nav_ring = std::make_unique<daemon::NavRing>(static_cast<std::size_t>(cfg.egomotion.ring_slots));
  }

  daemon::StageOptions so;
  so.seed = cfg.mrf.seed;
  for (NavInput& n : nav) so.nav_rings.push_back(n.ring.get());
  if (perception_nav_ring) so.nav_rings.push_back(perception_nav_ring.get());
  daemon::Stages stages = daemon::make_stages(cfg, so);
  daemon::log_stages(*logger, stages);

  PipelineMetrics metrics;
  RtLog rx_log(static_cast<std::size_t>(cfg.log.ring_slots), lvl);
  RtLog perception_log(static_cast<std::size_t>(cfg.log.ring_slots), lvl);
  PacketRing ring(static_cast<std::size_t>(cfg.pipeline.packet_ring_slots));
  TripleBuffer<daemon::GridSnapshot> grids(Perception::snapshot_prototype(cfg, stages));
  Perception perception(cfg, std::move(stages), metrics, perception_log, &grids);
  if (perception_nav_ring) perception.set_nav_ring(*perception_nav_ring, cfg);
  Wakeup wake;
  std::atomic<bool> perception_stop{false};
  RxThread rx(cfg, ring, metrics, rx_log, wake);
  if (rx.rcvbuf_bytes() < cfg.lidar.rcvbuf_bytes) {
    logger->warn("lidar socket receive buffer is {} bytes, {} requested (raise net.core.rmem_max; "
                 "the kernel reports twice the size it grants)",
                 rx.rcvbuf_bytes(), cfg.lidar.rcvbuf_bytes);
  }

  daemon::TelemetryInputs ti;
  ti.metrics = &metrics;
  ti.stages = &perception.stages();
  ti.logs = {&rx_log, &perception_log};
  for (NavInput& n : nav) ti.logs.push_back(n.log.get());
  ti.grids = &grids;
  ti.rings = [&] {
    std::vector<daemon::RingFill> r{{"packets", ring.fill_ratio()},
                                    {"log_rx", rx_log.fill_ratio()},
                                    {"log_perception", perception_log.fill_ratio()}};
    for (const NavInput& n : nav) {
      r.push_back({n.which == NavSensor::Imu ? "nav_imu" : "nav_gps", n.ring->fill_ratio()});
    }
    if (perception_nav_ring) r.push_back({"nav_perception", perception_nav_ring->fill_ratio()});
    return r;
  };
  ti.logger = logger;
  ti.notifier = &notifier;
  ti.render_png = daemon::grid_png_renderer();
  daemon::Telemetry telemetry(cfg, std::move(ti));

  // Each thread reports its real-time settings once and counts down when it runs.
  std::latch running(2);
  std::string rx_rt, perception_rt, sampler_rt;
  std::thread rx_thread([&] {
    rx_rt = daemon::apply_thread_settings("terraind-rx", cfg.threads.rx_priority,
                                          cfg.threads.rx_cpus).message;
    running.count_down();
    rx.run();
  });
  std::thread perception_thread([&] {
    perception_rt = daemon::apply_thread_settings("terraind-perc", cfg.threads.perception_priority,
                                                  cfg.threads.perception_cpus).message;
    // The sampler's workers were started with the stages, on the main thread: they take the
    // perception thread's priority and CPU set here, or a classify would wait for a worker
    // that runs below it.
    std::mutex sampler_rt_mutex;
    perception.on_worker_threads([&](int) {
      const std::string m = daemon::apply_thread_settings(
          "terraind-mrf", cfg.threads.perception_priority, cfg.threads.perception_cpus).message;
      if (m.empty()) return;
      const std::lock_guard<std::mutex> lock(sampler_rt_mutex);
      sampler_rt = m;
    });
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
  // The serial readers (after the stages exist: the egomotion thread drains their rings).
  std::vector<std::unique_ptr<daemon::NavReader>> nav_readers;
  for (NavInput& n : nav) {
    nav_readers.push_back(std::make_unique<daemon::NavReader>(
        std::move(n.port), n.which, cfg, *n.ring, metrics.nav[static_cast<std::size_t>(n.which)], *n.log));
    logger->info("egomotion: {} on {}", nav_sensor_name(n.which),
                 n.which == NavSensor::Imu ? cfg.egomotion.imu.device : cfg.egomotion.gps.device);
  }
  if (!rx_rt.empty()) logger->warn("rx thread: {}", rx_rt);
  if (!perception_rt.empty()) logger->warn("perception thread: {}", perception_rt);
  if (!sampler_rt.empty()) logger->warn("sampler worker threads: {}", sampler_rt);
  if (!cfg.threads.perception_cpus.empty() &&
      cfg.threads.perception_cpus.size() < static_cast<std::size_t>(cfg.mrf.threads) &&
      (cfg.mrf.sampler == "production" || cfg.mrf.sampler == "multicore")) {
    logger->warn("threads.perception_cpus names {} CPU(s) for mrf.threads {}: the sampler's "
                 "workers share them with the perception thread and add nothing",
                 cfg.threads.perception_cpus.size(), cfg.mrf.threads);
  }
  if (!rx.kernel_stamps()) logger->warn("no kernel arrival stamps (SO_TIMESTAMPNS): stamped after recvmsg");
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
  for (auto& r : nav_readers) r->stop();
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
