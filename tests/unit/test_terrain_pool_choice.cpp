// mrf.pool_choose_scans (docs/mrf.md, "Where a second thread pays"): the production sampler's
// first 2K scans alternate between the calling thread alone and the pool, and the path whose
// MRF stage had the lower 90th percentile of wall time is kept. The labels do not depend on
// the path, so the trial changes only when the grid is ready. The real RELLIS-3D scan, its
// shipped configuration and model (a 60 m grid: 13,689 cells, on the pool by default).
#include <gtest/gtest.h>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "test_data.hpp"

namespace {

namespace tt = terraind::terrain;
namespace t = terraind::test;

tt::ClassifierConfig rellis_config(const std::vector<std::string>& sets) {
  std::vector<std::string> all = {"mrf.runs=1"};  // one run a scan keeps the test short
  all.insert(all.end(), sets.begin(), sets.end());
  return terraind::setup::classifier_config(
      terraind::config::load_file(t::source_dir() / "config/examples/rellis-os1.yaml", all));
}

const tt::Model& rellis_model() {
  static const tt::Model m = terraind::config::load_model_file(t::source_dir() / "config/models/os1-rellis.yaml");
  return m;
}

}  // namespace

TEST(TerrainPoolChoice, TheTrialAlternatesThePathsThenKeepsTheFasterOne) {
  const auto pts = terraind::files::read_kitti_scan(t::data("rellis3d-00000/000104.bin"));
  constexpr int kScans = 3;
  tt::TerrainClassifier trial(rellis_config({"mrf.threads=2", "mrf.pool_choose_scans=" + std::to_string(kScans)}),
                              rellis_model());
  // the same scans on one thread throughout: the labels the trial must give on either path
  tt::TerrainClassifier alone(rellis_config({"mrf.threads=2", "mrf.pool_min_cells=1000000"}), rellis_model());
  ASSERT_TRUE(trial.pool_choice().trial);
  EXPECT_FALSE(trial.pool_choice().decided);
  EXPECT_EQ(trial.pool_choice().pool_threads, 2);
  std::vector<std::uint8_t> a(pts.size()), b(pts.size());
  std::vector<int> threads;
  int chosen_on = -1;
  for (int s = 0; s < 2 * kScans + 3; ++s) {
    const tt::ScanStats& st = trial.classify(pts, a);
    threads.push_back(st.sampler_threads);
    if (st.sampler_path_chosen) {
      EXPECT_EQ(chosen_on, -1) << "chosen twice";
      chosen_on = s;
    }
    EXPECT_EQ(alone.classify(pts, b).sampler_threads, 1);
    EXPECT_EQ(trial.grid().labels, alone.grid().labels) << "scan " << s;
    EXPECT_EQ(a, b) << "scan " << s;
  }
  EXPECT_EQ(chosen_on, 2 * kScans - 1);  // the last trial scan decides
  const tt::PoolChoice& p = trial.pool_choice();
  ASSERT_TRUE(p.decided);
  EXPECT_EQ(p.scans, kScans);
  for (int path = 0; path < 2; ++path) {
    EXPECT_GT(p.median_ms[static_cast<std::size_t>(path)], 0.0F);
    EXPECT_GE(p.p90_ms[static_cast<std::size_t>(path)], p.median_ms[static_cast<std::size_t>(path)]);
  }
  // the lower 90th percentile wins (of three scans: the slowest)
  EXPECT_EQ(p.threads, p.p90_ms[1] < p.p90_ms[0] ? 2 : 1);
  const std::vector<int> expect_trial = {1, 2, 1, 2, 1, 2};
  EXPECT_EQ(std::vector<int>(threads.begin(), threads.begin() + 2 * kScans), expect_trial);
  for (std::size_t s = 2 * kScans; s < threads.size(); ++s) EXPECT_EQ(threads[s], p.threads) << "scan " << s;
  std::printf("MRF stage on one thread: median %.3f ms, p90 %.3f ms; on the pool: %.3f, %.3f; kept %d thread(s)\n",
              static_cast<double>(p.median_ms[0]), static_cast<double>(p.p90_ms[0]),
              static_cast<double>(p.median_ms[1]), static_cast<double>(p.p90_ms[1]), p.threads);
}

// Without a pool of two or more, or with a sampler that has no second path, there is nothing
// to try: the configured path is used from the first scan.
TEST(TerrainPoolChoice, NothingToTryWithoutAPoolOrWithAnotherSampler) {
  const auto pts = terraind::files::read_kitti_scan(t::data("rellis3d-00000/000104.bin"));
  for (const auto& sets : std::vector<std::vector<std::string>>{
           {"mrf.threads=1", "mrf.pool_choose_scans=2"},
           {"mrf.sampler=feature", "mrf.pool_choose_scans=2"},
           {"mrf.threads=2", "mrf.pool_choose_scans=0"}}) {
    tt::TerrainClassifier c(rellis_config(sets), rellis_model());
    EXPECT_FALSE(c.pool_choice().trial) << sets[0];
    std::vector<std::uint8_t> out(pts.size());
    const int first = c.classify(pts, out).sampler_threads;
    for (int s = 0; s < 4; ++s) {
      const tt::ScanStats& st = c.classify(pts, out);
      EXPECT_EQ(st.sampler_threads, first) << sets[0];
      EXPECT_FALSE(st.sampler_path_chosen);
    }
  }
}

TEST(TerrainPoolChoice, TheScanCountIsValidated) {
  tt::ClassifierConfig k;
  k.pool_choose_scans = -1;
  EXPECT_THROW(tt::TerrainClassifier(k, rellis_model()), std::invalid_argument);
  k.pool_choose_scans = tt::kMaxPoolChooseScans + 1;
  EXPECT_THROW(tt::TerrainClassifier(k, rellis_model()), std::invalid_argument);
  for (const char* bad : {"-1", "1001", "2.5"}) {
    try {
      (void)terraind::config::load_string(std::string("mrf:\n  pool_choose_scans: ") + bad + "\n", "t.yaml", ".");
      FAIL() << "no error for pool_choose_scans " << bad;
    } catch (const terraind::config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mrf.pool_choose_scans"), std::string::npos) << e.what();
    }
  }
}
