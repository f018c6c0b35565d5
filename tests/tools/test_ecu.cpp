// terraind_test_ecu: the test ECU as a program. Listens on 127.0.0.1:PORT for the socket
// back-end's datagrams for DURATION seconds, prints one line per DriveCommand and a summary,
// and exits 1 when a frame failed its CRC or counter check or the period strayed more than
// TOLERANCE ms from PERIOD.
//   terraind_test_ecu --port 29536 [--duration-s 10] [--period-ms 100] [--tolerance-ms 50]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "test_ecu.hpp"

int main(int argc, char** argv) {
  int port = 29536;
  double duration_s = 10.0;
  double period_ms = 100.0;
  double tolerance_ms = 50.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help") {
      std::puts("usage: terraind_test_ecu [--port N] [--duration-s S] [--period-ms P] [--tolerance-ms T]");
      return 0;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "terraind_test_ecu: %s needs a value\n", a.c_str());
      return 2;
    }
    const double v = std::atof(argv[++i]);
    if (a == "--port") port = static_cast<int>(v);
    else if (a == "--duration-s") duration_s = v;
    else if (a == "--period-ms") period_ms = v;
    else if (a == "--tolerance-ms") tolerance_ms = v;
    else {
      std::fprintf(stderr, "terraind_test_ecu: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    terraind::test::TestEcu ecu(static_cast<std::uint16_t>(port));
    std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
    ecu.stop();
    const auto frames = ecu.frames();
    for (const auto& f : frames) {
      std::printf("%.6f counter %2u mode %u speed %6.2f steering %+7.2f state %u reasons 0x%02x crc %s counter %s\n",
                  static_cast<double>(f.arrival_ns) * 1e-9, f.cmd.alive_counter,
                  static_cast<unsigned>(f.cmd.mode), f.cmd.speed_mps, f.cmd.steering_deg,
                  static_cast<unsigned>(f.status.state), f.status.reasons, f.crc_ok ? "ok" : "BAD",
                  f.counter_ok ? "ok" : "JUMP");
    }
    const auto r = ecu.report();
    std::printf("frames %llu status %llu bad_crc %llu counter_jumps %llu period min %.1f mean %.1f max %.1f ms\n",
                static_cast<unsigned long long>(r.drive_frames), static_cast<unsigned long long>(r.status_frames),
                static_cast<unsigned long long>(r.bad_crc), static_cast<unsigned long long>(r.counter_jumps),
                r.min_period_ms, r.mean_period_ms, r.max_period_ms);
    const bool period_bad = r.drive_frames > 1 && (r.max_period_ms > period_ms + tolerance_ms ||
                                                   r.min_period_ms < period_ms - tolerance_ms);
    return (r.bad_crc > 0 || r.counter_jumps > 0 || period_bad) ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terraind_test_ecu: %s\n", e.what());
    return 2;
  }
}
