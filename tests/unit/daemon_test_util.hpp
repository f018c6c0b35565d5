// Support code for the tests that start the real `terraind` binary: free loopback ports, temporary
// folders, the one child-process class (Child), a minimal HTTP GET, a fake NOTIFY_SOCKET, and a
// sender that replays a real capture's lidar datagrams over UDP to 127.0.0.1.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "terraind/hal/pcap_source.hpp"
#include "test_data.hpp"

extern char** environ;

namespace terraind::test {

/// A port on 127.0.0.1 that was free a moment ago, for a child to bind. Taken below the
/// kernel's ephemeral range (net.ipv4.ip_local_port_range), at random: a port the kernel hands
/// out to a bind(0) or connect() of any other test running in parallel can never be one of
/// these, so the child's bind does not race them (a port from bind(0), released, could be
/// handed to the next socket another test opens).
inline std::uint16_t free_port(int type) {
  int low = 32768;
  {
    std::ifstream in("/proc/sys/net/ipv4/ip_local_port_range");
    in >> low;
  }
  std::random_device rd;
  std::mt19937 gen(rd());
  const int first = 10000;
  const int last = low - 1;
  for (int attempt = 0; attempt < 200 && last > first; ++attempt) {
    const int port = std::uniform_int_distribution<int>(first, last)(gen);
    const int fd = ::socket(AF_INET, type | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    if (ok) return static_cast<std::uint16_t>(port);
  }
  // No room below the ephemeral range: one the kernel hands out.
  const int fd = ::socket(AF_INET, type | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() /
           ("terraind-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// temp_dir() that is removed again when the test ends, also when an ASSERT returns early.
class TempDir {
 public:
  explicit TempDir(const std::string& name) : path_(temp_dir(name)) {}
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// Whole file as text ("" when missing).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

/// A program (the terraind binary) as a child process, for every test that starts one.
/// stdout and stderr go to `log_file` (a file, never a pipe: a pipe nobody reads would block a
/// chatty child). The environment is the test's own plus `env` ("NAME=value", replacing a
/// variable of the same name).
/// Nothing is left behind: the destructor kills and reaps the child, and the child gets
/// SIGKILL from the kernel when the test process dies (PR_SET_PDEATHSIG), e.g. when ctest kills
/// a test at its TIMEOUT, so no daemon keeps a port or a file open after its test. The child
/// inherits no descriptor but 0-2 (close_range), so it holds none of the test's sockets.
/// Between fork() and execve() only async-signal-safe calls run (the test may have threads).
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::vector<std::string>& env,
        const std::filesystem::path& log_file)
      : log_(log_file) {
    if (args.empty()) throw std::runtime_error("Child: no program");
    // Everything execve() needs is built before fork().
    std::vector<std::string> envs;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string v = *e;
      const std::string name = v.substr(0, v.find('='));
      bool replaced = false;
      for (const auto& x : env) replaced = replaced || x.substr(0, x.find('=')) == name;
      if (!replaced) envs.push_back(v);
    }
    envs.insert(envs.end(), env.begin(), env.end());
    std::vector<char*> argv, envp;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    for (const auto& e : envs) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    const std::string log = log_file.string();
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    if (pid_ == 0) {
      (void)::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(126);  // the test died before the line above
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0) ::_exit(125);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      const int devnull = ::open("/dev/null", O_RDONLY);
      if (devnull >= 0) ::dup2(devnull, 0);
      (void)::syscall(SYS_close_range, 3U, ~0U, 0U);
      ::execve(argv[0], argv.data(), envp.data());
      ::_exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  void signal(int sig) const {
    if (!reaped_) ::kill(pid_, sig);
  }
  void terminate() const { signal(SIGTERM); }
  /// Exit status, or -1 on timeout (the child keeps running) / death by a signal.
  int wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (reaped()) return status_;
      if (std::chrono::steady_clock::now() >= end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  /// Sends `sig` and waits for the exit (status, -1 if killed by a signal). A child still
  /// running after `timeout` is a hang: it is killed and -1 returned.
  int stop(int sig, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    signal(sig);
    const int st = wait(timeout);
    if (!reaped_) {
      ::kill(pid_, SIGKILL);
      int s = 0;
      ::waitpid(pid_, &s, 0);
      reaped_ = true;
      status_ = -1;
    }
    return st;
  }
  [[nodiscard]] bool running() { return !reaped(); }
  /// Everything the child wrote so far.
  [[nodiscard]] std::string output() const { return slurp(log_); }
  /// Polls the output until it holds `text`; false after `timeout` or when the child exited
  /// without writing it.
  bool wait_for_output(const std::string& text, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const bool exited = reaped();
      if (output().find(text) != std::string::npos) return true;
      if (exited || std::chrono::steady_clock::now() >= end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  bool reaped() {
    if (reaped_) return true;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      reaped_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    }
    return reaped_;
  }
  std::filesystem::path log_;
  pid_t pid_ = -1;
  bool reaped_ = false;
  int status_ = -1;
};

/// GET `path` from 127.0.0.1:port; returns the body ("" on failure).
inline std::string http_get(std::uint16_t port, const std::string& path, int* status = nullptr) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  (void)::send(fd, req.data(), req.size(), 0);
  std::string resp;
  char buf[65536];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5000) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    resp.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const auto sp = resp.find(' ');
  if (status != nullptr) *status = sp == std::string::npos ? 0 : std::atoi(resp.c_str() + sp + 1);
  const auto body = resp.find("\r\n\r\n");
  return body == std::string::npos ? "" : resp.substr(body + 4);
}

/// Prometheus text -> {"name{labels}": value}.
inline std::map<std::string, double> parse_metrics(const std::string& text) {
  std::map<std::string, double> m;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto sp = line.rfind(' ');
    m[line.substr(0, sp)] = std::stod(line.substr(sp + 1));
  }
  return m;
}

/// How many descriptors process `pid` has open (its /proc/PID/fd entries).
inline long open_fds(pid_t pid) {
  std::error_code ec;
  long n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  return n;
}

/// The sum of terraind_packets_dropped_total over its reasons.
inline double packets_dropped(const std::map<std::string, double>& m) {
  double dropped = 0;
  for (const auto& [k, v] : m) {
    if (k.rfind("terraind_packets_dropped_total{", 0) == 0) dropped += v;
  }
  return dropped;
}

/// Polls /metrics until every received datagram is accounted for (decoded or dropped), the
/// packet ring is empty and at least `min_received` came in: then the counters must add up
/// exactly. The metrics then, or nothing after `timeout`.
inline std::optional<std::map<std::string, double>> settled_metrics(
    std::uint16_t status_port, double min_received, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    auto m = parse_metrics(http_get(status_port, "/metrics"));
    const double rx = m["terraind_packets_received_total"];
    if (rx > 0 && rx >= min_received && rx == m["terraind_packets_decoded_total"] + packets_dropped(m) &&
        m["terraind_ring_fill_ratio{ring=\"packets\"}"] == 0.0) {
      return m;
    }
    if (std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

/// A fake systemd notification socket (AF_UNIX datagram), as systemd creates for Type=notify.
class NotifySocket {
 public:
  explicit NotifySocket(const std::filesystem::path& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    ::unlink(path.c_str());
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error("cannot bind " + path.string());
    }
  }
  ~NotifySocket() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  /// The next message, or "" after `timeout`.
  std::string receive(std::chrono::milliseconds timeout) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return "";
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
  }
  /// Waits until a message containing `what` arrives; false on timeout.
  bool wait_for(const std::string& what, std::chrono::milliseconds timeout) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (receive(left).find(what) != std::string::npos) return true;
    }
    return false;
  }
  [[nodiscard]] std::string env() const { return "NOTIFY_SOCKET=" + path_.string(); }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

/// Sends the lidar data datagrams (UDP port 2368) of a real capture to 127.0.0.1:port, at the
/// capture's timing divided by `speedup`. Returns the number sent.
inline std::size_t send_capture(const std::filesystem::path& pcap, std::uint16_t port,
                                double speedup, std::size_t max_packets = SIZE_MAX) {
  hal::PcapSource src({.file = pcap, .dst_port = 2368});
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  hal::Datagram d;
  std::size_t sent = 0;
  std::int64_t first = -1;
  const auto t0 = std::chrono::steady_clock::now();
  while (sent < max_packets && src.next(d, 0) == hal::ReadStatus::Ok) {
    if (first < 0) first = d.arrival_ns;
    // The captures here last seconds: a packet stamped more than a minute (at this speed) after
    // the first, or before it, is a broken clock; stop sending rather than sleep it out (the
    // caller's count of packets sent then fails the test).
    const double wait_s = static_cast<double>(d.arrival_ns - first) * 1e-9 / speedup;
    if (!(wait_s >= 0.0 && wait_s <= 60.0)) break;
    std::this_thread::sleep_until(
        t0 + std::chrono::nanoseconds(static_cast<std::int64_t>(
                 static_cast<double>(d.arrival_ns - first) / speedup)));
    if (::sendto(fd, d.bytes.data(), d.size, 0, reinterpret_cast<sockaddr*>(&a), sizeof a) ==
        static_cast<ssize_t>(d.size)) {
      ++sent;
    }
  }
  ::close(fd);
  return sent;
}

/// A model file for the classifier: the shipped one if present, else one trained now with
/// `terraind train` on a SemanticKITTI scan (written into `dir`).
inline std::filesystem::path model_file(const std::filesystem::path& dir) {
  const auto shipped = source_dir() / "config/models/hdl64e-semantickitti.yaml";
  if (std::filesystem::exists(shipped)) return shipped;
  const auto out = dir / "model.yaml";
  const std::string cmd = std::string(TERRAIND_BINARY) + " train --config " +
                          (source_dir() / "config/examples/hdl64e-kitti.yaml").string() +
                          " --set model.path= --label-map " +
                          (source_dir() / "config/labels/semantickitti.yaml").string() +
                          " --scan " + data("semantickitti/sequences/00/velodyne/000000.bin").string() +
                          " --labels " + data("semantickitti/sequences/00/labels/000000.label").string() +
                          " --out " + out.string() + " > " + (dir / "train.log").string() + " 2>&1";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("training a model failed: " + cmd);
  return out;
}

/// `terraind run` on config/examples/loopback.yaml with its lidar and status endpoint on free
/// loopback ports and its CAN log and notify socket in `dir`, plus `sets` (KEY=VALUE, applied
/// after those) and `env` ("NAME=value", e.g. WATCHDOG_USEC). The caller waits for READY=1 on
/// `notify`.
struct LoopbackDaemon {
  std::uint16_t lidar_port = free_port(SOCK_DGRAM);
  std::uint16_t status_port = free_port(SOCK_STREAM);
  NotifySocket notify;
  Child child;
  LoopbackDaemon(const std::filesystem::path& dir, const std::vector<std::string>& sets,
                 std::vector<std::string> env = {})
      : notify(dir / "notify.sock"), child(args(dir, sets), with_notify(std::move(env)), dir / "terraind.log") {}

 private:
  std::vector<std::string> with_notify(std::vector<std::string> env) const {
    env.push_back(notify.env());
    return env;
  }
  std::vector<std::string> args(const std::filesystem::path& dir, const std::vector<std::string>& sets) const {
    std::vector<std::string> a{TERRAIND_BINARY, "run", "--config",
                               (source_dir() / "config/examples/loopback.yaml").string(),
                               "--set", "lidar.port=" + std::to_string(lidar_port),
                               "--set", "status.address=127.0.0.1:" + std::to_string(status_port),
                               "--set", "can.log_path=" + (dir / "commands.log").string()};
    for (const std::string& x : sets) {
      a.push_back("--set");
      a.push_back(x);
    }
    return a;
  }
};

}  // namespace terraind::test
