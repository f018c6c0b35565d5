// A test ECU: the vehicle side of the bus, on the local-socket back-end. It receives every
// frame on 127.0.0.1, and checks each DriveCommand the way a vehicle would: CRC valid (E2E
// over the data id), alive counter advancing by one modulo 16, and the period between frames.
// Used by the unit tests (in-process thread) and by the terraind_test_ecu tool.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "terraind/hal/can_bus.hpp"
#include "terraind/pipeline/vehicle/frames.hpp"

namespace terraind::test {

struct EcuFrame {
  std::int64_t arrival_ns = 0;    ///< CLOCK_MONOTONIC at the ECU, when its thread read the frame
  /// The sender's stamp on the frame (CLOCK_REALTIME when the socket back-end sent it). Tests
  /// time the sender on it: unlike arrival_ns it does not move when the ECU thread is late.
  std::int64_t stamp_ns = 0;
  vehicle::DriveCommand cmd;
  vehicle::StatusReport status;   ///< the Status that followed (state Starting if none yet)
  bool crc_ok = false;
  bool counter_ok = false;        ///< previous counter + 1 mod 16 (true for the first)
};

struct EcuReport {
  std::uint64_t drive_frames = 0;
  std::uint64_t status_frames = 0;
  std::uint64_t bad_crc = 0;          ///< DriveCommand or Status with a wrong CRC / length
  std::uint64_t counter_jumps = 0;    ///< DriveCommand counters not previous + 1
  std::uint64_t other_ids = 0;
  std::uint64_t malformed = 0;        ///< datagrams that were not frames
  double min_period_ms = 0.0;
  double max_period_ms = 0.0;
  double mean_period_ms = 0.0;
};

class TestEcu {
 public:
  explicit TestEcu(std::uint16_t port = 0, std::uint32_t drive_id = vehicle::kDefaultDriveCommandId,
                   std::uint32_t status_id = vehicle::kDefaultStatusId)
      : rx_(port), drive_id_(drive_id), status_id_(status_id) {
    frames_.reserve(1 << 16);
    thread_ = std::thread([this] { loop(); });
  }
  ~TestEcu() { stop(); }
  TestEcu(const TestEcu&) = delete;
  TestEcu& operator=(const TestEcu&) = delete;

  [[nodiscard]] std::uint16_t port() const { return rx_.port(); }
  /// Reports to the sender what its controller would: an error frame (hal::kCanErr* class
  /// bits, data[1] the controller state). 1 sent, -1 before the first frame came.
  int report_error(std::uint32_t error_class, std::uint8_t controller_state = 0) {
    hal::CanFrame e;
    e.error = true;
    e.id = error_class;
    e.dlc = 8;
    e.data[1] = controller_state;
    return rx_.send_back(e);
  }
  void stop() {
    run_ = false;
    if (thread_.joinable()) thread_.join();
  }
  [[nodiscard]] std::vector<EcuFrame> frames() const {
    std::lock_guard<std::mutex> l(mu_);
    return frames_;
  }
  /// Summary; periods over the DriveCommand arrivals from index `from` on.
  [[nodiscard]] EcuReport report(std::size_t from = 0) const {
    std::lock_guard<std::mutex> l(mu_);
    EcuReport r = counts_;
    r.malformed = rx_.malformed();
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = std::max<std::size_t>(from, 1); i < frames_.size(); ++i) {
      const double p = static_cast<double>(frames_[i].arrival_ns - frames_[i - 1].arrival_ns) * 1e-6;
      r.min_period_ms = n == 0 ? p : std::min(r.min_period_ms, p);
      r.max_period_ms = n == 0 ? p : std::max(r.max_period_ms, p);
      sum += p;
      ++n;
    }
    r.mean_period_ms = n > 0 ? sum / static_cast<double>(n) : 0.0;
    return r;
  }

 private:
  void loop() {
    while (run_) {
      hal::CanFrame f;
      const int got = rx_.receive(f, 20'000'000);
      if (got <= 0) continue;
      std::lock_guard<std::mutex> l(mu_);
      if (f.id == drive_id_) {
        EcuFrame e;
        e.arrival_ns = rx_.last_arrival_ns();
        e.stamp_ns = f.stamp_ns;
        e.crc_ok = vehicle::decode_drive_command(f.data.data(), f.dlc, static_cast<std::uint16_t>(drive_id_),
                                                 e.cmd) == vehicle::FrameStatus::Ok;
        if (!e.crc_ok) ++counts_.bad_crc;
        e.counter_ok = frames_.empty() || !e.crc_ok ||
                       e.cmd.alive_counter == ((frames_.back().cmd.alive_counter + 1) & 0x0F);
        if (!e.counter_ok) ++counts_.counter_jumps;
        ++counts_.drive_frames;
        frames_.push_back(e);
      } else if (f.id == status_id_) {
        ++counts_.status_frames;
        vehicle::StatusReport s;
        if (vehicle::decode_status(f.data.data(), f.dlc, static_cast<std::uint16_t>(status_id_), s) !=
            vehicle::FrameStatus::Ok) {
          ++counts_.bad_crc;
        } else if (!frames_.empty()) {
          frames_.back().status = s;
        }
      } else {
        ++counts_.other_ids;
      }
    }
  }

  hal::CanSocketReceiver rx_;
  std::uint32_t drive_id_;
  std::uint32_t status_id_;
  std::atomic<bool> run_{true};
  mutable std::mutex mu_;
  std::vector<EcuFrame> frames_;
  EcuReport counts_;
  std::thread thread_;
};

}  // namespace terraind::test
