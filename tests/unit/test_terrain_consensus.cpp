// The consensus of annealing runs (mrf.runs, docs/terrain.md "Consensus of runs"): with K runs
// each cell takes the label most of K single runs, seeded run_seed(seed, 0..K-1), give it, a
// tie with the first run's label keeping it. On the real RELLIS-3D scan with its shipped
// configuration and model, the rules that act after the sampler (cell, edge and flat-cell
// rules) switched off, so that the grid is the sampler's.
#include <gtest/gtest.h>

#include <array>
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
using terraind::Terrain;

struct Classified {
  std::vector<Terrain> labels;
  int disputed = -1;        // ScanStats::disputed_cells
  int sampler_threads = 0;  // ScanStats::sampler_threads
};

Classified classified(int runs, std::uint64_t seed, const std::vector<terraind::Point>& pts, int threads = 2,
                      const std::string& pool_min_cells = "4096") {
  const auto cfg = terraind::config::load_file(
      t::source_dir() / "config/examples/rellis-os1.yaml",
      {"features.cell_obstacle_m=0", "features.edge_obstacle_m=0", "features.flat_ground_m=0",
       "mrf.runs=" + std::to_string(runs), "mrf.seed=" + std::to_string(seed),
       "mrf.threads=" + std::to_string(threads), "mrf.pool_min_cells=" + pool_min_cells});
  tt::TerrainClassifier c(terraind::setup::classifier_config(cfg),
                          terraind::config::load_model_file(t::source_dir() / "config/models/os1-rellis.yaml"));
  std::vector<std::uint8_t> out(pts.size());
  const tt::ScanStats& s = c.classify(pts, out);
  EXPECT_EQ(s.sampler_status, terraind::mrf::ProblemStatus::Ok);
  EXPECT_EQ(s.sweeps, runs * 20);  // the shipped schedule: 20 sweeps a run, no early stop
  return {{c.grid().labels.begin(), c.grid().labels.end()}, s.disputed_cells, s.sampler_threads};
}

std::vector<Terrain> grid_of(int runs, std::uint64_t seed, const std::vector<terraind::Point>& pts,
                             int threads = 2) {
  return classified(runs, seed, pts, threads).labels;
}

}  // namespace

// mrf.threads and mrf.pool_min_cells reach the classifier's sampler: the 60 m grid (117 x 117
// = 13,689 cells) runs on the pool by default and on one thread above its cell count; the
// labels are the same.
TEST(TerrainConsensus, PoolThresholdReachesTheSampler) {
  const auto pts = terraind::files::read_kitti_scan(t::data("rellis3d-00000/000104.bin"));
  const Classified pooled = classified(1, 1, pts, 2, "4096");
  const Classified alone = classified(1, 1, pts, 2, "13690");
  EXPECT_EQ(pooled.sampler_threads, 2);
  EXPECT_EQ(alone.sampler_threads, 1);
  EXPECT_EQ(pooled.labels, alone.labels);
}

TEST(TerrainConsensus, EachCellTakesTheLabelMostOfTheRunsGaveIt) {
  const auto pts = terraind::files::read_kitti_scan(t::data("rellis3d-00000/000104.bin"));
  constexpr int kRuns = 5;
  constexpr std::uint64_t kSeed = 7;
  std::vector<std::vector<Terrain>> single;
  single.reserve(kRuns);
  for (int r = 0; r < kRuns; ++r) single.push_back(grid_of(1, tt::run_seed(kSeed, r), pts));
  const Classified voted = classified(kRuns, kSeed, pts);
  const std::vector<Terrain>& consensus = voted.labels;
  ASSERT_EQ(consensus.size(), single[0].size());
  EXPECT_EQ(tt::run_seed(kSeed, 0), kSeed);  // one run is the single-run classifier

  std::size_t disputed = 0, not_first = 0, wrong = 0;
  for (std::size_t c = 0; c < consensus.size(); ++c) {
    std::array<int, 4> votes{};
    for (const auto& g : single) ++votes[static_cast<std::size_t>(g[c])];
    Terrain expect = single[0][c];
    for (std::size_t l = 0; l < votes.size(); ++l) {
      if (votes[l] > votes[static_cast<std::size_t>(expect)]) expect = static_cast<Terrain>(l);
    }
    if (votes[static_cast<std::size_t>(single[0][c])] < kRuns) ++disputed;
    if (expect != single[0][c]) ++not_first;
    if (consensus[c] != expect) ++wrong;
  }
  EXPECT_EQ(wrong, 0U);
  EXPECT_EQ(static_cast<std::size_t>(voted.disputed), disputed);  // ScanStats::disputed_cells
  EXPECT_EQ(classified(1, kSeed, pts).disputed, 0);
  // The runs do disagree (else the vote would decide nothing), and the majority overrules the
  // first run in some cells (else returning the first run would pass too).
  EXPECT_GT(disputed, 100U);
  EXPECT_GT(not_first, 20U);
}

// As repeatable as one run: the same seed gives the same grid, on one sampler thread as on two
// (the production sampler's random numbers depend on the position in the work only).
TEST(TerrainConsensus, TheVoteIsRepeatableForAnyThreadCount) {
  const auto pts = terraind::files::read_kitti_scan(t::data("rellis3d-00000/000104.bin"));
  const std::vector<Terrain> a = grid_of(5, 3, pts);
  EXPECT_EQ(grid_of(5, 3, pts), a);
  EXPECT_EQ(grid_of(5, 3, pts, 1), a);
  EXPECT_NE(grid_of(5, 4, pts), a);  // and the seed does matter
}

TEST(TerrainConsensus, TheRunCountIsValidated) {
  for (const int runs : {0, tt::kMaxRuns + 1}) {
    tt::ClassifierConfig k;
    k.runs = runs;
    EXPECT_THROW(tt::TerrainClassifier(k, terraind::config::load_model_file(
                                              t::source_dir() / "config/models/os1-rellis.yaml")),
                 std::invalid_argument)
        << runs;
  }
}
