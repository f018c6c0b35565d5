// Scan folders on the real KITTI / SemanticKITTI scans in ../shared/data.
#include <gtest/gtest.h>
#include <unistd.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "terraind/hal/scan_folder_source.hpp"
#include "test_data.hpp"

using terraind::Point;
using terraind::hal::ScanFolderConfig;
using terraind::hal::ScanFolderSource;
using terraind::hal::ScanReadStatus;
namespace fs = std::filesystem;

namespace {

/// The file's floats, read independently of the source (host is little-endian x86/ARM).
std::vector<float> raw_floats(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<float> v(static_cast<std::size_t>(fs::file_size(p)) / sizeof(float));
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
  return v;
}

fs::path temp_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("terraind-scans-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_bytes(const fs::path& p, std::size_t n) {
  std::ofstream out(p, std::ios::binary);
  std::vector<char> z(n, 0);
  out.write(z.data(), static_cast<std::streamsize>(n));
}

}  // namespace

TEST(ScanFolder, ReadsSemanticKittiSequenceWithTimes) {
  ScanFolderSource src({.path = terraind::test::data("semantickitti/sequences/00")});
  ASSERT_EQ(src.size(), 10U);
  EXPECT_TRUE(src.has_times());
  EXPECT_EQ(src.info(0).file.filename(), "000000.bin");
  EXPECT_EQ(src.info(9).file.filename(), "000009.bin");
  // times.txt: line 1 "0.000000e+00", line 2 "1.037359e-01", line 3 "2.073381e-01".
  EXPECT_TRUE(src.info(1).has_stamp);
  EXPECT_EQ(src.info(0).stamp_ns, 0);
  EXPECT_EQ(src.info(1).stamp_ns, 103'735'900);
  EXPECT_EQ(src.info(2).stamp_ns, 207'338'100);
  // 000000.bin is 1,994,688 bytes: 124,668 points, the largest of the ten.
  EXPECT_EQ(src.max_points(), 124'668U);

  std::vector<Point> pts;
  pts.reserve(src.max_points());
  std::size_t index = 0;
  std::size_t scans = 0;
  while (src.next(pts, index) == ScanReadStatus::Ok) {
    const auto raw = raw_floats(src.info(index).file);
    ASSERT_EQ(pts.size() * 4, raw.size()) << index;
    for (std::size_t k = 0; k < pts.size(); k += 997) {  // a spread of points, first included
      EXPECT_EQ(pts[k].x_m, raw[4 * k]);
      EXPECT_EQ(pts[k].y_m, raw[4 * k + 1]);
      EXPECT_EQ(pts[k].z_m, raw[4 * k + 2]);
      EXPECT_EQ(pts[k].intensity, raw[4 * k + 3]);
      EXPECT_EQ(pts[k].stamp_ns, src.info(index).stamp_ns);
    }
    EXPECT_EQ(pts.back().x_m, raw[raw.size() - 4]);
    // HDL-64E on the KITTI car: ranges up to ~120 m, reflectance 0..1, and the ground
    // (the most common height) about 1.73 m below the sensor.
    std::vector<float> z;
    for (const Point& p : pts) {
      EXPECT_LT(std::hypot(p.x_m, p.y_m, p.z_m), 130.0F);
      EXPECT_GE(p.intensity, 0.0F);
      EXPECT_LE(p.intensity, 1.0F);
      if (std::hypot(p.x_m, p.y_m) < 20.0F) z.push_back(p.z_m);
    }
    std::sort(z.begin(), z.end());
    EXPECT_NEAR(z[z.size() / 4], -1.73F, 0.25F) << index;  // lower quartile: ground
    ++scans;
  }
  EXPECT_EQ(scans, 10U);
  EXPECT_EQ(src.next(pts, index), ScanReadStatus::End);
  EXPECT_EQ(src.stats().scans, 10U);
}

TEST(ScanFolder, ReadsWithoutReallocatingOnceCapacitySuffices) {
  ScanFolderSource odo({.path = terraind::test::data("kitti-odometry-00/velodyne")});
  ScanFolderSource sem({.path = terraind::test::data("semantickitti/sequences/00/velodyne")});
  ASSERT_EQ(odo.size(), 6U);
  // Given as the velodyne/ folder, times.txt beside it still applies.
  EXPECT_TRUE(odo.has_times());
  EXPECT_EQ(odo.info(5).stamp_ns, sem.info(5).stamp_ns);
  std::vector<Point> a;
  std::vector<Point> b;
  a.reserve(odo.max_points());
  b.reserve(sem.max_points());
  const Point* a0 = a.data();
  const Point* b0 = b.data();
  for (std::size_t i = 0; i < odo.size(); ++i) {
    ASSERT_EQ(odo.read(i, a), ScanReadStatus::Ok) << odo.error();
    ASSERT_EQ(sem.read(i, b), ScanReadStatus::Ok) << sem.error();
    EXPECT_EQ(a.data(), a0);
    EXPECT_EQ(b.data(), b0);
    // Scans 0-5 of SemanticKITTI sequence 00 are the same files as kitti-odometry-00.
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(Point)));
  }
}

TEST(ScanFolder, RejectsFilesThatAreNotWholePoints) {
  const fs::path d = temp_dir("bad-size");
  write_bytes(d / "000000.bin", 32);
  write_bytes(d / "000001.bin", 17);
  write_bytes(d / "000002.bin", 0);
  ScanFolderSource src({.path = d});
  ASSERT_EQ(src.size(), 3U);
  EXPECT_FALSE(src.has_times());
  std::vector<Point> pts;
  ASSERT_EQ(src.read(0, pts), ScanReadStatus::Ok);
  EXPECT_EQ(pts.size(), 2U);
  EXPECT_EQ(src.read(1, pts), ScanReadStatus::Error);
  EXPECT_NE(src.error().find("000001.bin"), std::string::npos) << src.error();
  EXPECT_NE(src.error().find("17 bytes"), std::string::npos) << src.error();
  EXPECT_NE(src.error().find("multiple of 16"), std::string::npos) << src.error();
  ASSERT_EQ(src.read(2, pts), ScanReadStatus::Ok);  // an empty scan is a scan of no points
  EXPECT_EQ(pts.size(), 0U);
  EXPECT_EQ(src.stats().rejected_files, 1U);
  EXPECT_EQ(src.read(3, pts), ScanReadStatus::Error);
  fs::remove_all(d.parent_path());
}

TEST(ScanFolder, StartUpErrorsNameWhatIsWrong) {
  auto message = [](const fs::path& p) {
    try {
      ScanFolderSource src({.path = p});
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("no-such-folder").find("no-such-folder"), std::string::npos);
  const fs::path empty = temp_dir("empty");
  EXPECT_NE(message(empty).find("no .bin"), std::string::npos);
  // A sequence whose times.txt is too short or holds something that is not a time.
  const fs::path seq = temp_dir("seq");
  fs::create_directories(seq / "velodyne");
  write_bytes(seq / "velodyne" / "000000.bin", 16);
  write_bytes(seq / "velodyne" / "000002.bin", 16);
  {
    std::ofstream t(seq / "times.txt");
    t << "0.0\n0.1\n";
  }
  EXPECT_NE(message(seq).find("needs line 3"), std::string::npos) << message(seq);
  {
    std::ofstream t(seq / "times.txt");
    t << "0.0\n0.1\nabc\n";
  }
  EXPECT_NE(message(seq).find("line 3"), std::string::npos) << message(seq);
  {
    std::ofstream t(seq / "times.txt");
    t << "0.0\n0.1\n0.25\n";
  }
  ScanFolderSource ok({.path = seq, .intensity_scale = 255.0F});
  EXPECT_EQ(ok.info(1).stamp_ns, 250'000'000);
  // The velodyne/ folder itself, written with a trailing separator, finds times.txt too.
  ScanFolderSource inner({.path = (seq / "velodyne").string() + "/"});
  EXPECT_TRUE(inner.has_times());
  EXPECT_EQ(inner.info(1).stamp_ns, 250'000'000);
  // A scan that is a dangling link, and one that is a folder: each is named, the listing
  // of the folder around them is not blamed.
  const fs::path linked = temp_dir("dangling");
  write_bytes(linked / "000000.bin", 16);
  fs::create_symlink(linked / "no-such-scan", linked / "000001.bin");
  const std::string dangling = message(linked);
  EXPECT_NE(dangling.find("000001.bin: No such file"), std::string::npos) << dangling;
  EXPECT_EQ(dangling.find("cannot list"), std::string::npos) << dangling;
  fs::remove(linked / "000001.bin");
  fs::create_directory(linked / "000001.bin");
  EXPECT_NE(message(linked).find("000001.bin is not a regular file"), std::string::npos) << message(linked);
  fs::remove_all(empty.parent_path());
}

TEST(ScanFolder, AReadErrorIsNamedAsSuchNotAsAShortFile) {
  // A folder (opened, but read() fails with EISDIR) stands in for a failing disk: the file is
  // listed as a scan, then reading it reports the error itself.
  const fs::path d = temp_dir("read-error");
  write_bytes(d / "000000.bin", 32);
  ScanFolderSource src({.path = d});
  ASSERT_EQ(src.size(), 1U);
  fs::remove(d / "000000.bin");
  fs::create_directory(d / "000000.bin");
  // Its size (the file system's own measure of a folder) must look like whole points.
  for (int k = 0; k < 64; ++k) {
    struct stat st {};
    ASSERT_EQ(::stat((d / "000000.bin").c_str(), &st), 0);
    if (st.st_size > 0 && st.st_size % 16 == 0) break;
    write_bytes(d / "000000.bin" / std::to_string(k), 0);
  }
  std::vector<Point> pts;
  EXPECT_EQ(src.read(0, pts), ScanReadStatus::Error);
  EXPECT_NE(src.error().find("000000.bin: "), std::string::npos) << src.error();
  EXPECT_NE(src.error().find("read failed: Is a directory"), std::string::npos) << src.error();
  EXPECT_EQ(src.stats().rejected_files, 1U);
  fs::remove_all(d.parent_path());
}

TEST(ScanFolder, ScalesIntensityWhenAsked) {
  ScanFolderSource raw({.path = terraind::test::data("semantickitti/sequences/03")});
  ScanFolderSource scaled({.path = terraind::test::data("semantickitti/sequences/03"),
                           .intensity_scale = 255.0F});
  std::vector<Point> a;
  std::vector<Point> b;
  ASSERT_EQ(raw.read(0, a), ScanReadStatus::Ok);
  ASSERT_EQ(scaled.read(0, b), ScanReadStatus::Ok);
  ASSERT_EQ(a.size(), b.size());
  float max_b = 0.0F;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_FLOAT_EQ(b[i].intensity, a[i].intensity * 255.0F);
    max_b = std::max(max_b, b[i].intensity);
  }
  EXPECT_GT(max_b, 100.0F);
  EXPECT_LE(max_b, 255.0F);
}
