// Scans that exist only as points: folders of KITTI-layout .bin files (float32 x, y, z,
// intensity per point, little-endian, 16 bytes a point), such as the SemanticKITTI
// sequences (sequences/NN/velodyne/NNNNNN.bin with sequences/NN/times.txt beside velodyne/).
// Files are taken in name order. Each scan is read into a std::vector<Point> the caller
// owns: once its capacity holds max_points() no read reallocates it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "terraind/pipeline/point.hpp"

namespace terraind::hal {

struct ScanFolderConfig {
  /// A sequence folder holding velodyne/ (and times.txt), the velodyne/ folder itself, or
  /// any folder of .bin scans (times.txt beside the files, if any).
  std::filesystem::path path;
  /// Multiplies the file's fourth value. KITTI reflectance is 0..1; 255 puts it on the
  /// 0-255 scale of decoded Velodyne points. The default keeps the file's values.
  float intensity_scale = 1.0F;
};

enum class ScanReadStatus : std::uint8_t {
  Ok,     ///< `points` holds the scan
  End,    ///< no more scans (next() only)
  Error,  ///< the file is unreadable or not a whole number of points; see error()
};

struct ScanFileInfo {
  std::filesystem::path file;
  std::uintmax_t bytes = 0;
  bool has_stamp = false;
  std::int64_t stamp_ns = 0;  ///< from times.txt (seconds since the sequence start)
  long long number = -1;      ///< NNNNNN of NNNNNN.bin; -1 when the name is not a number
};

struct ScanFolderStats {
  std::uint64_t scans = 0;           ///< scans read
  std::uint64_t points = 0;
  std::uint64_t rejected_files = 0;  ///< size not a multiple of 16, unreadable, changed
};

class ScanFolderSource {
 public:
  /// Lists the folder. Throws std::runtime_error naming the path when it is missing, holds
  /// no .bin file, or has a times.txt that is unreadable or too short for the scans'
  /// numbers (naming the line).
  explicit ScanFolderSource(const ScanFolderConfig& config);

  [[nodiscard]] std::size_t size() const { return files_.size(); }
  [[nodiscard]] const ScanFileInfo& info(std::size_t i) const { return files_.at(i); }
  /// Points of the largest scan: reserve this much once, at start-up.
  [[nodiscard]] std::size_t max_points() const { return max_points_; }
  [[nodiscard]] bool has_times() const { return has_times_; }
  [[nodiscard]] const std::filesystem::path& scan_dir() const { return scan_dir_; }

  /// Reads scan `i` into `points` (resized to its point count; every point's stamp_ns is
  /// the scan's time, 0 without times.txt; azimuth and laser are unknown and left 0).
  [[nodiscard]] ScanReadStatus read(std::size_t i, std::vector<Point>& points);
  /// Reads the scan after the previous next() (the first one at the start); End after the
  /// last. `index` receives the scan's position in the folder.
  [[nodiscard]] ScanReadStatus next(std::vector<Point>& points, std::size_t& index);

  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const ScanFolderStats& stats() const { return stats_; }

 private:
  ScanFolderConfig cfg_;
  std::filesystem::path scan_dir_;
  std::vector<ScanFileInfo> files_;
  std::size_t max_points_ = 0;
  std::size_t cursor_ = 0;
  bool has_times_ = false;
  std::string error_;
  ScanFolderStats stats_;
};

}  // namespace terraind::hal
