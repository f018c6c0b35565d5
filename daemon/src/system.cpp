#include "terraind/daemon/system.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <systemd/sd-daemon.h>

#include <cerrno>
#include <csignal>
#include <cstring>

namespace terraind::daemon {

std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal flag must be lock-free");

namespace {
void handle_stop_signal(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }
}  // namespace

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = handle_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
}

Notifier::Notifier() {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_period_ns_ = static_cast<std::int64_t>(usec) * 1000 / 2;
  }
}

void Notifier::ready() const { (void)sd_notify(0, "READY=1\nSTATUS=processing scans"); }
void Notifier::stopping() const { (void)sd_notify(0, "STOPPING=1\nSTATUS=shutting down"); }
void Notifier::watchdog() const { (void)sd_notify(0, "WATCHDOG=1"); }
void Notifier::status(const std::string& text) const {
  (void)sd_notify(0, ("STATUS=" + text).c_str());
}

RtResult apply_thread_settings(const char* thread_name, int priority, const std::vector<int>& cpus) {
  RtResult r;
  (void)pthread_setname_np(pthread_self(), thread_name);
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e != 0) {
      r.scheduling_ok = false;
      r.message += std::string("SCHED_FIFO priority ") + std::to_string(priority) +
                   " not permitted (" + std::strerror(e) +
                   "; needs CAP_SYS_NICE or LimitRTPRIO), running SCHED_OTHER";
    }
  }
  if (!cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cpus) CPU_SET(static_cast<std::size_t>(c), &set);
    const int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (e != 0) {
      r.affinity_ok = false;
      if (!r.message.empty()) r.message += "; ";
      r.message += std::string("CPU affinity not applied (") + std::strerror(e) + ")";
    }
  }
  return r;
}

std::string lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    return std::string("mlockall failed (") + std::strerror(errno) +
           "; needs CAP_IPC_LOCK or LimitMEMLOCK), memory stays pageable";
  }
  return {};
}

}  // namespace terraind::daemon
