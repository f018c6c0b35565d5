// KITTI-layout scan folders (see scan_folder_source.hpp).
#include "terraind/hal/scan_folder_source.hpp"
#include "../byte_order.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace terraind::hal {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kPointBytes = 16;  // 4 x float32
/// Points converted per read(2)-sized chunk: 64 KiB on the stack, no heap.
constexpr std::size_t kChunkPoints = 4096;

using bytes::le_float;

/// times.txt: one time in seconds per line ("1.037359e-01"); line k is scan number k.
std::vector<double> read_times(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("scan folder: cannot read " + file.string());
  std::vector<double> t;
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    std::size_t b = 0;
    while (b < line.size() && line[b] == ' ') ++b;
    if (b == line.size()) continue;  // blank lines (a trailing newline) carry nothing
    double v = 0.0;
    const char* first = line.data() + b;
    const char* last = line.data() + line.size();
    auto [p, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || p != last || !std::isfinite(v)) {
      throw std::runtime_error("scan folder: " + file.string() + " line " + std::to_string(n) +
                               ": '" + line + "' is not a time in seconds");
    }
    t.push_back(v);
  }
  return t;
}

/// The scan number of "000123.bin" (all digits), or -1.
long long scan_number(const fs::path& file) {
  const std::string stem = file.stem().string();
  if (stem.empty() || stem.size() > 12) return -1;
  long long v = 0;
  auto [p, ec] = std::from_chars(stem.data(), stem.data() + stem.size(), v);
  return (ec == std::errc() && p == stem.data() + stem.size()) ? v : -1;
}

/// A file descriptor closed on scope exit (open/read/close: no heap, unlike stdio).
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

/// Reads exactly `n` bytes unless the file ends or fails first; returns the bytes read and
/// sets `err` to the errno of a failed read (0 when the file ended).
std::size_t read_full(int fd, std::uint8_t* buf, std::size_t n, int& err) {
  std::size_t got = 0;
  err = 0;
  while (got < n) {
    const ssize_t r = ::read(fd, buf + got, n - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) err = errno;
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  return got;
}

}  // namespace

ScanFolderSource::ScanFolderSource(const ScanFolderConfig& config) : cfg_(config) {
  // "seq/velodyne/" names the folder "seq/velodyne": without the trailing separator.
  fs::path p = cfg_.path.lexically_normal();
  if (p.filename().empty() && p.has_parent_path()) p = p.parent_path();
  std::error_code ec;
  if (!fs::is_directory(p, ec)) {
    throw std::runtime_error("scan folder: " + p.string() + " is not a folder");
  }
  fs::path times;
  if (fs::is_directory(p / "velodyne", ec)) {
    scan_dir_ = p / "velodyne";
    times = p / "times.txt";
  } else {
    scan_dir_ = p;
    // SemanticKITTI keeps times.txt beside velodyne/; a plain folder may hold its own.
    times = fs::exists(p / "times.txt", ec) ? p / "times.txt" : p.parent_path() / "times.txt";
    if (p.filename() != "velodyne" && !fs::exists(p / "times.txt", ec)) times.clear();
  }
  // One error code for the listing, one per entry: a .bin that cannot be taken as a scan is
  // named, never skipped or blamed on the folder.
  fs::directory_iterator it(scan_dir_, ec);
  for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const fs::directory_entry& e = *it;
    if (e.path().extension() != ".bin") continue;
    std::error_code fe;
    const bool regular = e.is_regular_file(fe);
    if (fe) throw std::runtime_error("scan folder: " + e.path().string() + ": " + fe.message());
    if (!regular) throw std::runtime_error("scan folder: " + e.path().string() + " is not a regular file");
    ScanFileInfo info;
    info.file = e.path();
    info.bytes = e.file_size(fe);
    if (fe) throw std::runtime_error("scan folder: " + e.path().string() + ": " + fe.message());
    files_.push_back(std::move(info));
  }
  if (ec) throw std::runtime_error("scan folder: cannot list " + scan_dir_.string() + ": " + ec.message());
  if (files_.empty()) throw std::runtime_error("scan folder: no .bin scans in " + scan_dir_.string());
  std::sort(files_.begin(), files_.end(),
            [](const ScanFileInfo& a, const ScanFileInfo& b) { return a.file.filename() < b.file.filename(); });
  for (auto& f : files_) {
    max_points_ = std::max<std::size_t>(max_points_, f.bytes / kPointBytes);
    f.number = scan_number(f.file);
  }

  if (!times.empty() && fs::exists(times, ec)) {
    const std::vector<double> t = read_times(times);
    for (auto& f : files_) {
      const long long k = f.number;
      if (k < 0) continue;  // not a numbered scan: no time for it
      if (static_cast<std::size_t>(k) >= t.size()) {
        throw std::runtime_error("scan folder: " + times.string() + " has " + std::to_string(t.size()) +
                                 " times, but " + f.file.filename().string() + " needs line " +
                                 std::to_string(k + 1));
      }
      f.has_stamp = true;
      f.stamp_ns = std::llround(t[static_cast<std::size_t>(k)] * 1e9);
    }
    has_times_ = true;
  }
}

ScanReadStatus ScanFolderSource::read(std::size_t i, std::vector<Point>& points) {
  if (i >= files_.size()) {
    error_ = "scan folder: no scan " + std::to_string(i) + " (the folder has " +
             std::to_string(files_.size()) + ")";
    return ScanReadStatus::Error;
  }
  const ScanFileInfo& info = files_[i];
  Fd f{::open(info.file.c_str(), O_RDONLY | O_CLOEXEC)};
  if (f.fd < 0) {
    error_ = "scan folder: cannot open " + info.file.string() + ": " + std::strerror(errno);
    ++stats_.rejected_files;
    return ScanReadStatus::Error;
  }
  // The size of the file as opened, not at listing time: it may have been replaced since.
  struct stat st {};
  if (::fstat(f.fd, &st) != 0 || st.st_size < 0) {
    error_ = "scan folder: cannot stat " + info.file.string();
    ++stats_.rejected_files;
    return ScanReadStatus::Error;
  }
  const auto bytes = static_cast<std::uintmax_t>(st.st_size);
  if (bytes % kPointBytes != 0) {
    error_ = "scan folder: " + info.file.string() + " is " + std::to_string(bytes) +
             " bytes, not a multiple of 16 (float32 x, y, z, intensity per point)";
    ++stats_.rejected_files;
    return ScanReadStatus::Error;
  }
  const std::size_t n = static_cast<std::size_t>(bytes / kPointBytes);
  points.resize(n);  // no reallocation when capacity() >= n
  std::array<std::uint8_t, kChunkPoints * kPointBytes> chunk;
  const std::int64_t stamp = info.has_stamp ? info.stamp_ns : 0;
  std::size_t done = 0;
  while (done < n) {
    const std::size_t want = std::min(kChunkPoints, n - done);
    int err = 0;
    if (read_full(f.fd, chunk.data(), want * kPointBytes, err) != want * kPointBytes) {
      error_ = "scan folder: " + info.file.string() +
               (err != 0 ? std::string(": read failed: ") + std::strerror(err) : std::string(" ended early")) +
               " (read " + std::to_string(done) + " of " + std::to_string(n) + " points)";
      points.resize(done);
      ++stats_.rejected_files;
      return ScanReadStatus::Error;
    }
    for (std::size_t k = 0; k < want; ++k) {
      const std::uint8_t* b = chunk.data() + k * kPointBytes;
      Point& pt = points[done + k];
      pt.x_m = le_float(b);
      pt.y_m = le_float(b + 4);
      pt.z_m = le_float(b + 8);
      pt.intensity = le_float(b + 12) * cfg_.intensity_scale;
      pt.stamp_ns = stamp;
      pt.azimuth_cdeg = 0;
      pt.laser = 0;
      pt.return_index = 0;
    }
    done += want;
  }
  ++stats_.scans;
  stats_.points += n;
  return ScanReadStatus::Ok;
}

ScanReadStatus ScanFolderSource::next(std::vector<Point>& points, std::size_t& index) {
  if (cursor_ >= files_.size()) return ScanReadStatus::End;
  index = cursor_++;
  return read(index, points);
}

}  // namespace terraind::hal
