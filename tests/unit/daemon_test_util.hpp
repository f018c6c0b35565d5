// Support code for the tests that start the real `terraind` binary: free loopback ports, a child
// process with its own environment, a minimal HTTP GET, a fake NOTIFY_SOCKET, and a sender that
// replays a real capture's lidar datagrams over UDP to 127.0.0.1.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "terraind/hal/pcap_source.hpp"
#include "test_data.hpp"

namespace terraind::test {

/// A port the kernel just handed out on 127.0.0.1 (then released).
inline std::uint16_t free_port(int type) {
  const int fd = ::socket(AF_INET, type, 0);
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

/// The terraind binary as a child process; stderr goes to `log_file`.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::vector<std::string>& env,
        const std::filesystem::path& log_file) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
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
  void terminate() const { ::kill(pid_, SIGTERM); }
  /// Exit status, or -1 on timeout / death by signal.
  int wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        reaped_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  [[nodiscard]] bool running() {
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      reaped_ = true;
      return false;
    }
    return true;
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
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

/// Whole file as text ("" when missing).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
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

}  // namespace terraind::test
