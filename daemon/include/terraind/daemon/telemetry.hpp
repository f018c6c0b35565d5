// The supervisor / telemetry thread (non-real-time): drains the real-time log rings into
// spdlog's asynchronous logger, serves the status endpoint (Boost.Beast: /metrics, /, /grid.png,
// /metrics.json), publishes each new grid on a local datagram socket, and sends the systemd
// watchdog only while scans keep completing. One Asio io_context, one thread; it may allocate.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/daemon/metrics_text.hpp"
#include "terraind/daemon/perception.hpp"
#include "terraind/daemon/system.hpp"
#include "terraind/pipeline/rt_log.hpp"
#include "terraind/pipeline/stage_metrics.hpp"
#include "terraind/pipeline/triple_buffer.hpp"

namespace spdlog {
class logger;
}

namespace terraind::daemon {

/// Grid datagram (docs/monitoring.md "Grid datagrams"): little-endian header + cell codes.
inline constexpr std::uint32_t kGridMagic = 0x44475254;  ///< bytes "TRGD"
inline constexpr std::uint16_t kGridVersion = 1;
inline constexpr std::size_t kGridHeaderBytes = 64;
inline constexpr std::size_t kGridChunkBytes = 60000;    ///< cells per datagram at most

/// Track datagram (docs/monitoring.md "Track datagrams"): sent after each grid's chunks with
/// tracking.enabled; a header, then one record per moving track.
inline constexpr std::uint32_t kTrackMagic = 0x544B5254;  ///< bytes "TRKT"
inline constexpr std::uint16_t kTrackVersion = 1;
inline constexpr std::size_t kTrackHeaderBytes = 32;
inline constexpr std::size_t kTrackRecordBytes = 32;

/// Encodes a snapshot's track datagram into `out` (kTrackHeaderBytes + track_count *
/// kTrackRecordBytes); returns its size.
std::size_t encode_tracks(const GridSnapshot& g, std::uint8_t* out);

/// Encodes the header of one grid chunk into `out` (kGridHeaderBytes).
void encode_grid_header(const GridSnapshot& g, std::uint32_t chunk_offset,
                        std::uint32_t chunk_bytes, std::uint8_t* out);

/// PNG of a grid snapshot in the thesis' colours (pipeline/terrain/grid_image.hpp).
std::function<std::string(const GridSnapshot&)> grid_png_renderer();

struct TelemetryInputs {
  PipelineMetrics* metrics = nullptr;
  const Stages* stages = nullptr;
  std::vector<RtLog*> logs;                     ///< one per real-time thread
  TripleBuffer<GridSnapshot>* grids = nullptr;
  std::function<std::vector<RingFill>()> rings; ///< current ring fills
  std::shared_ptr<spdlog::logger> logger;
  const Notifier* notifier = nullptr;
  /// Renders a grid as PNG bytes (empty function: no picture on the status page).
  std::function<std::string(const GridSnapshot&)> render_png;
};

class Telemetry {
 public:
  /// Binds the status endpoint and the grid socket (throws std::runtime_error naming the
  /// address on failure, before READY=1).
  Telemetry(const config::Config& cfg, TelemetryInputs in);
  ~Telemetry();
  Telemetry(const Telemetry&) = delete;
  Telemetry& operator=(const Telemetry&) = delete;

  /// Runs until a stop signal arrives (g_stop_signal) or stop() is called; then calls
  /// `on_stop` once (STOPPING=1, stop the other threads) and returns after draining the logs.
  void run(const std::function<void()>& on_stop);
  void stop();
  /// The port the status endpoint listens on (0 when off); useful with port 0.
  [[nodiscard]] std::uint16_t status_port() const;
  /// Writes pending log records to the logger (also done every tick).
  void drain_logs();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraind::daemon
