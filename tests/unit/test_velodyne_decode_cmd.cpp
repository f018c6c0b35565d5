// `terraind decode` end to end on the real captures: frame files, summary, exit status.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sys/wait.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terrain_test_util.hpp"
#include "test_data.hpp"
#include "velodyne_test_util.hpp"

namespace fs = std::filesystem;

namespace {
struct CmdResult {
  int status = -1;
  std::string out;
};
CmdResult run(const std::string& args) {
  const std::string cmd = std::string(TERRAIND_BINARY) + " decode " + args + " 2>&1";
  CmdResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}
std::string pcap(const char* f) { return terraind::test::data(std::string("velodyne/pcap/") + f).string(); }
std::string cal(const char* f) { return terraind::test::data(std::string("velodyne/calibration/") + f).string(); }
}  // namespace

TEST(VelodyneDecodeCommand, AtWallCaptureWithTruncatedRecord) {
  const fs::path out = terraind::test::temp_file("decode-atwall");
  fs::remove_all(out);
  const CmdResult r = run("--pcap " + pcap("hdl64e-atwall.pcap") + " --calibration " +
                    cal("hdl64e-atwall.db.xml") + " --sensor hdl64e --out " + out.string());
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("truncated_records 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ends in a truncated record"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frame 000000"), std::string::npos);
  EXPECT_NE(r.out.find("full 1, partial 2"), std::string::npos) << r.out;
  // The original HDL-64E has one return: nothing repeated across dual-return blocks.
  EXPECT_NE(r.out.find("return_mode strongest"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dual_duplicates 0"), std::string::npos) << r.out;
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(out)) frames.push_back(e.path());
  std::sort(frames.begin(), frames.end());
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[0].filename(), "frame_000000.bin");
  EXPECT_EQ(frames[2].filename(), "frame_000002.bin");
  // KITTI layout: 16 bytes per point; frame 1 is the complete revolution of 89,105 points.
  EXPECT_EQ(fs::file_size(frames[1]), 89'105U * 16U);
  std::ifstream f(frames[1], std::ios::binary);
  std::vector<float> v(89'105U * 4U);
  f.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * 4));
  ASSERT_TRUE(f);
  double max_r = 0.0;
  for (std::size_t i = 0; i < v.size(); i += 4) {
    ASSERT_GE(v[i + 3], 0.0F);
    ASSERT_LE(v[i + 3], 255.0F);
    ASSERT_TRUE(std::isfinite(v[i]) && std::isfinite(v[i + 1]) && std::isfinite(v[i + 2]));
    max_r = std::max(max_r, std::hypot(double(v[i]), double(v[i + 1])));
  }
  EXPECT_LT(max_r, 131.0);  // the 64E's range
  // Ring-major like KITTI's files: the classifier finds the scan lines by stride 1 and the
  // 64 rings by the azimuth wrapping round, as it does for SemanticKITTI scans.
  namespace tt = terraind::terrain;
  const tt::Model m = terraind::test::extraction_model({tt::Feature::ScanlineRoughness, tt::Feature::RingSlope});
  tt::TerrainClassifier c({}, m);
  c.compute_features(terraind::files::read_kitti_scan(frames[1]));
  EXPECT_EQ(c.scanline_stride(), 1);
  EXPECT_FALSE(c.scanlines_by_laser());
  EXPECT_EQ(c.ring_count(), 64);
}

TEST(VelodyneDecodeCommand, RecognisesTheSensorOrAsksForIt) {
  const fs::path out = terraind::test::temp_file("decode-vlp");
  fs::remove_all(out);
  CmdResult r = run("--pcap " + pcap("vlp16-short.pcap") + " --calibration " + cal("VLP-16.db.xml") +
              " --out " + out.string());
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("sensor: vlp16"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out / "frame_000001.bin"));
  // A VLP-16 capture with an HDL-32E calibration and no --sensor: ambiguous.
  r = run("--pcap " + pcap("vlp16-short.pcap") + " --calibration " + cal("32db.yaml") + " --out " +
          out.string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("--sensor"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("disagrees"), std::string::npos) << r.out;
  // --sensor given with a calibration of another sensor: rejected naming the counts.
  r = run("--pcap " + pcap("vlp16-short.pcap") + " --calibration " + cal("32db.yaml") +
          " --sensor vlp16 --out " + out.string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("32 lasers"), std::string::npos) << r.out;
  r = run("--pcap " + pcap("vlp16-short.pcap") + " --calibration " + cal("32db.yaml") +
          " --sensor vlp32 --out " + out.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("--sensor"), std::string::npos) << r.out;
  r = run("--pcap does-not-exist.pcap --calibration " + cal("32db.yaml") + " --sensor hdl32e --out " +
          out.string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("no such file"), std::string::npos) << r.out;
  r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--calibration"), std::string::npos);
}
