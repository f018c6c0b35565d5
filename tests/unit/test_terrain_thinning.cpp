// tests/eval/thin_rings.py, which makes the HDL-32E and VLP-16 models' training scans:
// SemanticKITTI HDL-64E scans cut down to the rings nearest the sensor's laser elevations.
// Checked with the classifier's own ring detection on the real scans it writes; and the VLP-16
// configuration's figures leave-one-sequence-out on those scans.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terrain_test_util.hpp"
#include "test_data.hpp"

namespace {

namespace fs = std::filesystem;
namespace tt = terraind::terrain;

std::string python() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"; }

int rings_of(const std::vector<terraind::Point>& pts) {
  tt::ClassifierConfig cfg;
  cfg.geometry = terraind::GridGeometry::from_size(60.0, 0.51282);
  tt::TerrainClassifier c(cfg, terraind::test::extraction_model({tt::Feature::RingSlope}));
  c.compute_features(pts);
  return c.ring_count();
}

/// The thinning script, ready for its arguments.
std::string thin_script() {
  return python() + " " + (terraind::test::source_dir() / "tests/eval/thin_rings.py").string();
}

/// Scans 0 and 9 of sequence `seq` as thinned into `out`: a label per point kept, between
/// `rings_lo` and `rings_hi` rings, and that share of the full scan's points.
void expect_thinned(const fs::path& seq, const fs::path& out, int rings_lo, int rings_hi, double share_lo,
                    double share_hi) {
  const std::string name = seq.filename().string();
  for (const char* stem : {"000000", "000009"}) {
    const auto full = terraind::files::read_kitti_scan(seq / "velodyne" / (std::string(stem) + ".bin"));
    const auto thin = terraind::files::read_kitti_scan(out / name / "velodyne" / (std::string(stem) + ".bin"));
    EXPECT_EQ(fs::file_size(out / name / "labels" / (std::string(stem) + ".label")), 4 * thin.size()) << stem;
    EXPECT_GE(rings_of(thin), rings_lo) << stem;
    EXPECT_LE(rings_of(thin), rings_hi) << stem;
    const double share = static_cast<double>(thin.size()) / static_cast<double>(full.size());
    EXPECT_GT(share, share_lo) << stem;
    EXPECT_LT(share, share_hi) << stem;
  }
}

TEST(TerrainThinning, KeepsTheRingsNearestTheHdl32eElevationsWithTheirLabels) {
  const fs::path out = fs::temp_directory_path() / "terraind_thin_rings";
  fs::remove_all(out);
  const fs::path seq = terraind::test::data("semantickitti/sequences/03");
  const std::string cmd = thin_script() + " " + out.string() + " " + seq.string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const char* stem : {"000000", "000009"}) {
    EXPECT_EQ(rings_of(terraind::files::read_kitti_scan(seq / "velodyne" / (std::string(stem) + ".bin"))), 64) << stem;
  }
  // 20 of the 64 rings: the HDL-32E's elevations -24.0 .. +1.33 deg, 1.33 deg apart
  expect_thinned(seq, out, 19, 20, 0.25, 0.40);
  fs::remove_all(out);
}

TEST(TerrainThinning, KeepsTheNineVlp16RingsInsideTheHdl64esView) {
  const fs::path out = fs::temp_directory_path() / "terraind_thin_rings_vlp16";
  fs::remove_all(out);
  const fs::path seq = terraind::test::data("semantickitti/sequences/03");
  const std::string script = thin_script();
  ASSERT_EQ(std::system((script + " --sensor vlp16 " + out.string() + " " + seq.string() + " > /dev/null 2>&1").c_str()), 0);
  ASSERT_NE(std::system((script + " --sensor vlp32 " + out.string() + " " + seq.string() + " > /dev/null 2>&1").c_str()), 0)
      << "an unknown sensor is refused";
  // -15 .. +1 deg, 2 deg apart: 9 of the VLP-16's 16 elevations, and the top ring for +3 deg
  // where it lies above 2.7 deg (scan 0)
  expect_thinned(seq, out, 9, 10, 0.12, 0.18);
  fs::remove_all(out);
}

namespace {

/// Cell-wise tp, fp, fn per label (Street, Rough, Obstacle) of `terraind eval --json`.
using Counts = std::array<std::array<long, 3>, 3>;

Counts cellwise_counts(const fs::path& json) {
  std::ifstream f(json);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  Counts c{};
  const char* names[3] = {"Street", "Rough", "Obstacle"};
  const auto at = text.find("\"cellwise\"");
  for (int l = 0; l < 3 && at != std::string::npos; ++l) {
    std::ostringstream pattern;
    pattern << '"' << names[l] << R"(": \{"tp": ([0-9]+), "fp": ([0-9]+), "fn": ([0-9]+))";
    const std::regex re(pattern.str());
    std::smatch m;
    const std::string rest = text.substr(at);
    if (std::regex_search(rest, m, re)) {
      for (int k = 0; k < 3; ++k) c[static_cast<std::size_t>(l)][static_cast<std::size_t>(k)] = std::stol(m[static_cast<std::size_t>(k + 1)]);
    }
  }
  return c;
}

/// Leave-one-sequence-out with vlp16.yaml on thinned sequences: train on four, evaluate the
/// fifth, cell-wise counts summed over the five folds.
Counts vlp16_loso(const fs::path& thinned, const fs::path& work, const std::string& sets) {
  const std::string bin = TERRAIND_BINARY;
  const fs::path src = terraind::test::source_dir();
  const std::string common = " --config " + (src / "config/examples/vlp16.yaml").string() + " --label-map " +
                             (src / "config/labels/semantickitti.yaml").string() + sets;
  const std::vector<std::string> seqs = {"00", "01", "03", "04", "10"};
  Counts sum{};
  for (const std::string& held : seqs) {
    const fs::path model = work / ("m" + held + ".yaml");
    const fs::path json = work / ("e" + held + ".json");
    std::string train = bin + " train" + common + " --out " + model.string();
    for (const std::string& s : seqs) {
      if (s != held) train += " --sequence " + (thinned / s).string();
    }
    EXPECT_EQ(std::system((train + " > /dev/null 2>&1").c_str()), 0) << train;
    const std::string eval = bin + " eval" + common + " --model " + model.string() + " --sequence " +
                             (thinned / held).string() + " --json " + json.string();
    EXPECT_EQ(std::system((eval + " > /dev/null 2>&1").c_str()), 0) << eval;
    const Counts c = cellwise_counts(json);
    for (std::size_t l = 0; l < 3; ++l) {
      for (std::size_t k = 0; k < 3; ++k) sum[l][k] += c[l][k];
    }
  }
  return sum;
}

/// The row of docs/terrain.md whose first cell starts with `key`, bold marks taken out.
std::string docs_row(const std::string& key) {
  std::ifstream f(terraind::test::source_dir() / "docs/terrain.md");
  std::string line;
  while (std::getline(f, line)) {
    std::string plain;
    for (const char ch : line) {
      if (ch != '*') plain += ch;
    }
    if (plain.rfind("| " + key, 0) == 0) return plain;
  }
  return {};
}

/// "P / R" of the three labels as docs/terrain.md's VLP-16 table writes them.
std::string figures(const Counts& c);

double precision(const std::array<long, 3>& c) { return static_cast<double>(c[0]) / static_cast<double>(std::max(1L, c[0] + c[1])); }
double recall(const std::array<long, 3>& c) { return static_cast<double>(c[0]) / static_cast<double>(std::max(1L, c[0] + c[2])); }

std::string figures(const Counts& c) {
  std::string out;
  for (std::size_t l = 0; l < 3; ++l) {
    char b[40];
    std::snprintf(b, sizeof b, " | %.3f / %.3f", precision(c[l]), recall(c[l]));
    out += b;
  }
  return out + " |";
}

}  // namespace

// vlp16.yaml's classifier settings (shape features from 6 points, beta 0.2, the cell rule at
// 0.8 m) on the scans thinned to the VLP-16's rings, held out sequence by sequence
// (docs/terrain.md, "The VLP-16 model"): measured Street 0.766 / 0.927, Rough 0.754 / 0.640,
// Obstacle 0.926 / 0.873. With the HDL-32E's settings instead (beta 0.4, 5 points, no cell
// rule) Street precision falls to 0.675 and Rough recall to 0.455: the rings lie too far apart
// for them.
TEST(TerrainThinning, Vlp16SettingsHoldOutSequenceBySequence) {
  const fs::path work = fs::temp_directory_path() / "terraind_vlp16_loso";
  fs::remove_all(work);
  const std::string script = thin_script();
  const fs::path thinned = work / "thin";
  std::string cmd = script + " --sensor vlp16 " + thinned.string();
  for (const std::string s : {"00", "01", "03", "04", "10"}) {
    cmd += ' ';
    cmd += terraind::test::data("semantickitti/sequences/" + s).string();
  }
  ASSERT_EQ(std::system((cmd + " > /dev/null 2>&1").c_str()), 0) << cmd;
  const Counts shipped = vlp16_loso(thinned, work, "");
  const Counts hdl32e = vlp16_loso(thinned, work,
                                   " --set mrf.beta=0.4 --set features.shape_min_points=5 --set features.cell_obstacle_m=0");
  std::printf("VLP-16 LOSO, vlp16.yaml: Street %.3f / %.3f, Rough %.3f / %.3f, Obstacle %.3f / %.3f; "
              "hdl32e.yaml's settings: Street %.3f / %.3f, Rough %.3f / %.3f, Obstacle %.3f / %.3f\n",
              precision(shipped[0]), recall(shipped[0]), precision(shipped[1]), recall(shipped[1]), precision(shipped[2]),
              recall(shipped[2]), precision(hdl32e[0]), recall(hdl32e[0]), precision(hdl32e[1]), recall(hdl32e[1]),
              precision(hdl32e[2]), recall(hdl32e[2]));
  EXPECT_GE(precision(shipped[0]), 0.75);
  EXPECT_GE(recall(shipped[0]), 0.90);
  EXPECT_GE(precision(shipped[1]), 0.72);
  EXPECT_GE(recall(shipped[1]), 0.60);
  EXPECT_GE(precision(shipped[2]), 0.90);
  EXPECT_GE(recall(shipped[2]), 0.85);
  // docs/terrain.md's table ("The VLP-16 model") holds these two rows' figures
  EXPECT_NE(docs_row("`vlp16.yaml`").find(figures(shipped)), std::string::npos)
      << docs_row("`vlp16.yaml`") << "\n" << figures(shipped);
  EXPECT_NE(docs_row("`hdl32e.yaml`'s").find(figures(hdl32e)), std::string::npos)
      << docs_row("`hdl32e.yaml`'s") << "\n" << figures(hdl32e);
  EXPECT_GT(precision(shipped[0]), precision(hdl32e[0]) + 0.05);
  EXPECT_GT(recall(shipped[1]), recall(hdl32e[1]) + 0.1);
  fs::remove_all(work);
}

}  // namespace
