// Start-up functions around the operating system: systemd notification, real-time scheduling,
// CPU affinity, memory locking, signals. Start-up tier (STYLE.md habit 5): may allocate, log.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace terraind::daemon {

/// sd_notify(3) through libsystemd; every call is a no-op when NOTIFY_SOCKET is unset, so the
/// daemon runs the same from a shell and in tests.
class Notifier {
 public:
  Notifier();
  void ready() const;      ///< READY=1 (+ STATUS=)
  void stopping() const;   ///< STOPPING=1
  void watchdog() const;   ///< WATCHDOG=1
  void status(const std::string& text) const;
  /// Half of WATCHDOG_USEC (the interval systemd's notify example uses), 0 when systemd asked
  /// for no watchdog.
  [[nodiscard]] std::int64_t watchdog_period_ns() const { return watchdog_period_ns_; }

 private:
  std::int64_t watchdog_period_ns_ = 0;
};

/// Outcome of applying a thread's real-time settings; `message` says what was not permitted.
struct RtResult {
  bool scheduling_ok = true;
  bool affinity_ok = true;
  std::string message;   ///< empty when everything was applied
};

/// SCHED_FIFO at `priority` (0: leave SCHED_OTHER) and affinity to `cpus` (empty: any) for the
/// calling thread. Never throws; a missing privilege is reported, the thread carries on.
RtResult apply_thread_settings(const char* thread_name, int priority, const std::vector<int>& cpus);

/// mlockall(MCL_CURRENT | MCL_FUTURE); returns an empty string or what went wrong.
std::string lock_memory();

/// SIGTERM / SIGINT set this flag (the handler does nothing else); SIGPIPE is ignored.
extern std::atomic<int> g_stop_signal;
void install_signal_handlers();

}  // namespace terraind::daemon
