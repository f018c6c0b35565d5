#include "terraind/daemon/telemetry.hpp"

#include "terraind/daemon/runtime.hpp"
#include "terraind/pipeline/terrain/grid_image.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <utility>  // Boost 1.74 Asio uses std::exchange without including it
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace terraind::daemon {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using udp = asio::ip::udp;

namespace {

void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f32(std::uint8_t* p, float f) {
  std::uint32_t u = 0;
  std::memcpy(&u, &f, 4);
  put_u32(p, u);
}

std::pair<std::string, std::string> split_endpoint(const std::string& hp) {
  const auto c = hp.rfind(':');
  return {hp.substr(0, c), hp.substr(c + 1)};
}

}  // namespace

std::size_t encode_tracks(const GridSnapshot& g, std::uint8_t* out) {
  std::memset(out, 0, kTrackHeaderBytes);
  put_u32(out + 0, kTrackMagic);
  put_u16(out + 4, kTrackVersion);
  put_u16(out + 6, static_cast<std::uint16_t>(kTrackHeaderBytes));
  put_u64(out + 8, g.scan_index);
  put_u64(out + 16, static_cast<std::uint64_t>(g.stamp_ns));
  put_u32(out + 24, static_cast<std::uint32_t>(g.track_count));
  put_u32(out + 28, static_cast<std::uint32_t>(kTrackRecordBytes));
  for (std::size_t i = 0; i < g.track_count; ++i) {
    const TrackSummary& t = g.tracks[i];
    std::uint8_t* r = out + kTrackHeaderBytes + i * kTrackRecordBytes;
    std::memset(r, 0, kTrackRecordBytes);
    put_u32(r + 0, t.id);
    r[4] = static_cast<std::uint8_t>(t.cls);
    put_f32(r + 8, t.x_m);
    put_f32(r + 12, t.y_m);
    put_f32(r + 16, t.yaw_rad);
    put_f32(r + 20, t.speed_mps);
    put_f32(r + 24, t.length_m);
    put_f32(r + 28, t.width_m);
  }
  return kTrackHeaderBytes + g.track_count * kTrackRecordBytes;
}

void encode_grid_header(const GridSnapshot& g, std::uint32_t chunk_offset,
                        std::uint32_t chunk_bytes, std::uint8_t* out) {
  std::memset(out, 0, kGridHeaderBytes);
  const auto cells = static_cast<std::uint32_t>(g.geometry.cells);
  put_u32(out + 0, kGridMagic);
  put_u16(out + 4, kGridVersion);
  put_u16(out + 6, static_cast<std::uint16_t>(kGridHeaderBytes));
  put_u64(out + 8, g.scan_index);
  put_u64(out + 16, static_cast<std::uint64_t>(g.stamp_ns));
  put_u32(out + 24, cells);  // width: cells along x
  put_u32(out + 28, cells);  // height: cells along y
  put_f32(out + 32, static_cast<float>(g.geometry.cell_m));
  put_f32(out + 36, static_cast<float>(g.geometry.origin_m()));  // x of the minimum corner
  put_f32(out + 40, static_cast<float>(g.geometry.origin_m()));  // y of the minimum corner
  put_u32(out + 44, cells * cells);                               // total cell bytes
  put_u32(out + 48, chunk_offset);
  put_u32(out + 52, chunk_bytes);
  put_f32(out + 56, g.command.speed_mps);
  put_f32(out + 60, g.command.steering_deg);
}

std::function<std::string(const GridSnapshot&)> grid_png_renderer() {
  return [](const GridSnapshot& g) {
    LabelGrid grid(g.geometry);
    for (std::size_t i = 0; i < g.cells.size() && i < grid.labels.size(); ++i) {
      grid.labels[i] = static_cast<Terrain>(g.cells[i] & 0x3);
    }
    constexpr int kScale = 3;
    const auto rgb = terrain::render_rgb(grid, kScale);
    const auto png = terrain::encode_png_rgb(g.geometry.cells * kScale, g.geometry.cells * kScale, rgb);
    return std::string(png.begin(), png.end());
  };
}

struct Telemetry::Impl {
  TelemetryInputs in;
  asio::io_context io{1};
  asio::steady_timer tick{io};
  asio::steady_timer watchdog_timer{io};
  asio::steady_timer accept_retry{io};
  std::unique_ptr<tcp::acceptor> acceptor;
  std::unique_ptr<udp::socket> grid_socket;
  udp::endpoint grid_dest;
  std::chrono::nanoseconds period{};
  std::chrono::nanoseconds client_timeout{};  ///< status.client_timeout_s: a request and its reply
  int max_clients = 0;                        ///< status.max_clients
  int clients = 0;                            ///< connections open now
  std::function<void()> on_stop;
  bool stopping = false;
  std::atomic<bool> stop_requested{false};
  std::uint64_t scans_at_last_ping = 0;
  std::uint64_t watchdog_pings = 0;
  // Latest grid, as served by the status page.
  bool have_grid = false;
  GridSnapshot last_grid;
  std::string last_png;
  std::vector<std::uint8_t> datagram;
  std::uint64_t log_dropped_reported = 0;

  void start_tick() {
    tick.expires_after(period);
    tick.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      on_tick();
      if (!stopping) start_tick();
    });
  }

  void start_watchdog() {
    const std::int64_t wd = in.notifier != nullptr ? in.notifier->watchdog_period_ns() : 0;
    if (wd <= 0) return;
    watchdog_timer.expires_after(std::chrono::nanoseconds(wd));
    watchdog_timer.async_wait([this](const boost::system::error_code& ec) {
      if (ec || stopping) return;
      // WATCHDOG=1 only while scans keep completing: a stalled pipeline (no sensor, a hung
      // stage) stops the pings and systemd restarts the daemon after WatchdogSec.
      const std::uint64_t scans = in.metrics->scans_total.get();
      if (scans > scans_at_last_ping) {
        in.notifier->watchdog();
        ++watchdog_pings;
      }
      scans_at_last_ping = scans;
      start_watchdog();
    });
  }

  void on_tick() {
    drain_logs();
    if (in.grids != nullptr && in.grids->take()) publish_grid(in.grids->front());
    if (g_stop_signal.load(std::memory_order_relaxed) != 0 || stop_requested.load()) begin_stop();
  }

  void begin_stop() {
    if (stopping) return;
    stopping = true;
    in.logger->info("stop requested (signal {}), shutting down",
                    g_stop_signal.load(std::memory_order_relaxed));
    if (on_stop) on_stop();
    tick.cancel();
    watchdog_timer.cancel();
    accept_retry.cancel();
    if (acceptor) {
      boost::system::error_code ec;
      acceptor->close(ec);
    }
    io.stop();
  }

  void drain_logs() {
    for (RtLog* l : in.logs) {
      while (LogRecord* r = l->front()) {
        write_record(*in.logger, *r);
        l->pop();
      }
    }
    std::uint64_t dropped = 0;
    for (RtLog* l : in.logs) dropped += l->dropped();
    if (dropped > log_dropped_reported) {
      in.logger->warn("{} log records dropped (log ring full)", dropped - log_dropped_reported);
      log_dropped_reported = dropped;
    }
  }

  void publish_grid(const GridSnapshot& g) {
    if (!g.valid) return;
    last_grid = g;
    have_grid = true;
    if (in.render_png) last_png = in.render_png(g);
    if (!grid_socket) return;
    const std::size_t total = g.cells.size();
    std::size_t off = 0;
    do {
      const std::size_t n = std::min(kGridChunkBytes, total - off);
      datagram.resize(kGridHeaderBytes + n);
      encode_grid_header(g, static_cast<std::uint32_t>(off), static_cast<std::uint32_t>(n),
                         datagram.data());
      std::memcpy(datagram.data() + kGridHeaderBytes, g.cells.data() + off, n);
      boost::system::error_code ec;
      grid_socket->send_to(asio::buffer(datagram), grid_dest, 0, ec);  // nobody listening: fine
      off += n;
    } while (off < total);
    if (g.has_tracks) {
      datagram.resize(kTrackHeaderBytes + g.track_count * kTrackRecordBytes);
      (void)encode_tracks(g, datagram.data());
      boost::system::error_code ec;
      grid_socket->send_to(asio::buffer(datagram), grid_dest, 0, ec);
    }
  }

  // --- status endpoint ---
  void accept() {
    acceptor->async_accept([this](const boost::system::error_code& ec, tcp::socket s) {
      if (stopping || ec == asio::error::operation_aborted) return;
      if (ec) {
        // Descriptors exhausted (EMFILE / ENFILE), no buffers or memory (ENOBUFS / ENOMEM): the
        // endpoint must not go dark for good (Asio itself retries an aborted connection).
        // Counted, said on the first and every 100th, tried again after 100 ms (a connection
        // still waiting would fail as fast).
        const std::uint64_t n = in.metrics->status_accept_errors.get();
        in.metrics->status_accept_errors.add();
        if (n % 100 == 0) {
          in.logger->warn("status endpoint: accept failed ({}); trying again every 100 ms", ec.message());
        }
        accept_retry.expires_after(std::chrono::milliseconds(100));
        accept_retry.async_wait([this](const boost::system::error_code& e) {
          if (!e && !stopping) accept();
        });
        return;
      }
      if (clients >= max_clients) {
        // Idle or slow clients hold every slot (each is closed after client_timeout): this
        // one is turned away at once rather than let descriptors run out.
        const std::uint64_t n = in.metrics->status_clients_refused.get();
        in.metrics->status_clients_refused.add();
        if (n % 100 == 0) {
          in.logger->warn("status endpoint: {} connections open (status.max_clients), one refused", clients);
        }
        boost::system::error_code ignored;
        s.close(ignored);
      } else {
        auto conn = std::make_shared<Connection>(std::move(s), this);
        conn->read();
      }
      if (!stopping) accept();
    });
  }

  std::string status_page() const {
    const PipelineMetrics& m = *in.metrics;
    std::ostringstream o;
    o << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>terraind</title>"
         "<meta http-equiv=\"refresh\" content=\"2\"><style>body{font-family:sans-serif}"
         "td{padding:0 1em}</style></head><body><h1>terraind</h1>";
    if (have_grid && !last_png.empty()) {
      o << "<p>Scan " << last_grid.scan_index << ": <img src=\"/grid.png?scan="
        << last_grid.scan_index << "\" alt=\"latest grid\" style=\"image-rendering:pixelated;"
        << "width:" << 4 * last_grid.geometry.cells << "px\"></p>";
    } else if (have_grid) {
      o << "<p>Scan " << last_grid.scan_index << " classified (no picture renderer in this build)</p>";
    } else {
      o << "<p>No classified grid yet.</p>";
    }
    o << "<table><tr><td>packets received</td><td>" << m.packets_received.get()
      << "</td></tr><tr><td>packets decoded</td><td>" << m.packets_decoded.get()
      << "</td></tr><tr><td>packets dropped</td><td>" << m.dropped_total()
      << "</td></tr><tr><td>scans</td><td>" << m.scans_total.get()
      << "</td></tr><tr><td>scans dropped</td><td>" << m.scans_dropped.get()
      << "</td></tr><tr><td>commands</td><td>" << m.commands_total.get()
      << "</td></tr><tr><td>deadline misses</td><td>" << m.stage(Stage::EndToEnd).misses.get()
      << "</td></tr><tr><td>end-to-end p99</td><td>"
      << static_cast<double>(m.stage(Stage::EndToEnd).wall.quantile_ns(0.99)) * 1e-6
      << " ms</td></tr></table><h2>Stages</h2><ul>";
    for (const auto& s : in.stages->present) o << "<li>" << s << "</li>";
    for (const auto& s : in.stages->absent) o << "<li>absent: " << s << "</li>";
    o << "</ul><p><a href=\"/metrics\">/metrics</a> <a href=\"/metrics.json\">/metrics.json</a>"
         "</p></body></html>\n";
    return o.str();
  }

  /// One request and its reply, each within client_timeout: a client that sends nothing, or
  /// reads nothing, is closed then (beast::tcp_stream's expiry), its descriptor freed.
  struct Connection : std::enable_shared_from_this<Connection> {
    beast::tcp_stream stream;
    Impl* owner;
    beast::flat_buffer buf;
    http::request<http::string_body> req;
    http::response<http::string_body> res;
    Connection(tcp::socket s, Impl* o) : stream(std::move(s)), owner(o) { ++owner->clients; }
    ~Connection() { --owner->clients; }
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;
    void read() {
      stream.expires_after(owner->client_timeout);
      http::async_read(stream, buf, req,
                       [self = shared_from_this()](const boost::system::error_code& ec,
                                                   std::size_t) {
                         if (!ec) self->respond();
                       });
    }
    void respond() {
      std::string target(req.target());
      if (auto q = target.find('?'); q != std::string::npos) target.resize(q);
      res.version(req.version());
      res.keep_alive(false);
      res.set(http::field::server, "terraind");
      res.set(http::field::cache_control, "no-store");
      if (req.method() != http::verb::get && req.method() != http::verb::head) {
        res.result(http::status::method_not_allowed);
        res.body() = "only GET\n";
      } else if (target == "/metrics") {
        res.result(http::status::ok);
        res.set(http::field::content_type, "text/plain; version=0.0.4");
        res.body() = prometheus_text(*owner->in.metrics, owner->in.rings());
      } else if (target == "/metrics.json") {
        res.result(http::status::ok);
        res.set(http::field::content_type, "application/json");
        res.body() = metrics_json(*owner->in.metrics, owner->in.rings(), *owner->in.stages);
      } else if (target == "/") {
        res.result(http::status::ok);
        res.set(http::field::content_type, "text/html; charset=utf-8");
        res.body() = owner->status_page();
      } else if (target == "/grid.png" && !owner->last_png.empty()) {
        res.result(http::status::ok);
        res.set(http::field::content_type, "image/png");
        res.body() = owner->last_png;
      } else {
        res.result(http::status::not_found);
        res.set(http::field::content_type, "text/plain");
        res.body() = "not found\n";
      }
      res.prepare_payload();
      stream.expires_after(owner->client_timeout);
      http::async_write(stream, res,
                        [self = shared_from_this()](const boost::system::error_code&, std::size_t) {
                          boost::system::error_code ec;
                          self->stream.socket().shutdown(tcp::socket::shutdown_both, ec);
                        });
    }
  };
};

Telemetry::Telemetry(const config::Config& cfg, TelemetryInputs in) : impl_(std::make_unique<Impl>()) {
  impl_->in = std::move(in);
  impl_->period = std::chrono::nanoseconds(
      static_cast<std::int64_t>(std::min(cfg.status.period_s, 0.1) * 1e9));
  impl_->client_timeout = std::chrono::nanoseconds(static_cast<std::int64_t>(cfg.status.client_timeout_s * 1e9));
  impl_->max_clients = cfg.status.max_clients;
  if (!cfg.status.address.empty()) {
    const auto [host, port] = split_endpoint(cfg.status.address);
    try {
      tcp::endpoint ep(asio::ip::make_address(host), static_cast<std::uint16_t>(std::stoi(port)));
      impl_->acceptor = std::make_unique<tcp::acceptor>(impl_->io);
      impl_->acceptor->open(ep.protocol());
      impl_->acceptor->set_option(asio::socket_base::reuse_address(true));
      impl_->acceptor->bind(ep);
      impl_->acceptor->listen();
    } catch (const std::exception& e) {
      throw std::runtime_error("status.address " + cfg.status.address +
                               ": cannot listen: " + e.what());
    }
  }
  if (!cfg.status.grid_publish_address.empty()) {
    const auto [host, port] = split_endpoint(cfg.status.grid_publish_address);
    try {
      impl_->grid_dest = udp::endpoint(asio::ip::make_address(host),
                                       static_cast<std::uint16_t>(std::stoi(port)));
      impl_->grid_socket = std::make_unique<udp::socket>(impl_->io);
      impl_->grid_socket->open(impl_->grid_dest.protocol());
    } catch (const std::exception& e) {
      throw std::runtime_error("status.grid_publish_address " + cfg.status.grid_publish_address +
                               ": " + e.what());
    }
  }
  if (impl_->in.grids != nullptr) impl_->last_grid = impl_->in.grids->front();
}

Telemetry::~Telemetry() = default;

std::uint16_t Telemetry::status_port() const {
  return impl_->acceptor ? impl_->acceptor->local_endpoint().port() : 0;
}

void Telemetry::drain_logs() { impl_->drain_logs(); }

void Telemetry::stop() {
  impl_->stop_requested = true;
}

void Telemetry::run(const std::function<void()>& on_stop) {
  impl_->on_stop = on_stop;
  if (impl_->acceptor) impl_->accept();
  impl_->start_tick();
  impl_->start_watchdog();
  impl_->io.run();
  impl_->drain_logs();
}

}  // namespace terraind::daemon
