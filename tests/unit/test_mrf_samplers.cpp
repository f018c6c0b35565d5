// Behaviour of the four Gibbs sampler variants (sampler.hpp): the single-obstacle rule of
// thesis 4.4.1, repeatability, warm start, stopping rule, and how the synchronous Multicore
// update differs from the exact samplers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "mrf_test_problems.hpp"
#include "terraind/config/terrain_section.hpp"
#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"
#include "test_data.hpp"

namespace terraind::mrf {
namespace {

constexpr const char* kVariants[] = {"basic", "feature", "multicore", "production"};

// The schedule of the shipped configurations: the defaults of the config's mrf section.
Schedule shipped_schedule() {
  const config::MrfConfig c;
  Schedule s;
  s.sweeps = c.sweeps;
  s.t_start = static_cast<float>(c.t_start);
  s.cooling = static_cast<float>(c.cooling);
  s.t_end = static_cast<float>(c.t_end);
  s.stop_change_fraction = static_cast<float>(c.stop_change_fraction);
  return s;
}

SamplerConfig config_for(int threads, bool energy = false) {
  SamplerConfig c;
  c.threads = threads;
  c.compute_energy = energy;
  return c;
}

const Problem& real_problem() {
  static const Problem p =
      test::scan_problem(test::data("semantickitti/sequences/00/velodyne/000000.bin"));
  return p;
}

// A 20 x 20 field of street cells (flat, smooth) with one cell 1.4 m high in the middle: a
// pole or thin tree. The neighbourhood term pulls it towards Street by 2 * (4 beta +
// 4 beta_diag) = 10.9 at most; its feature term is far larger, so it must stay an Obstacle.
Problem single_obstacle_problem() {
  Problem p;
  p.width = 20;
  p.height = 20;
  p.model = test::thesis_like_model();
  p.state.assign(400, CellState::Data);
  p.features.resize(800);
  for (int i = 0; i < 400; ++i) {
    p.features[static_cast<std::size_t>(2 * i)] = 0.01F + 0.002F * static_cast<float>(i % 7);
    p.features[static_cast<std::size_t>(2 * i + 1)] = 0.04F + 0.01F * static_cast<float>(i % 5);
  }
  p.features[2 * (10 * 20 + 9)] = 0.3F;
  p.features[2 * (10 * 20 + 9) + 1] = 1.4F;
  return p;
}

TEST(MrfSamplers, SingleObstacleAmongStreetSurvivesAnnealing) {
  const Problem p = single_obstacle_problem();
  for (const char* name : kVariants) {
    const auto s = make_sampler(name, config_for(2));
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      std::vector<Terrain> labels(400, Terrain::Unknown);
      ASSERT_TRUE(s->run(p, labels, shipped_schedule(), seed).ok());
      EXPECT_EQ(labels[10 * 20 + 9], Terrain::Obstacle) << name << " seed " << seed;
      int street = 0;
      for (const Terrain t : labels) street += t == Terrain::Street ? 1 : 0;
      EXPECT_EQ(street, 399) << name << " seed " << seed;
    }
  }
}

TEST(MrfSamplers, FixedCellsStayUnknownAndOthersGetSampledLabels) {
  const Problem& p = real_problem();
  for (const char* name : kVariants) {
    const auto s = make_sampler(name, config_for(2));
    std::vector<Terrain> labels(p.state.size(), Terrain::Obstacle);
    const SampleStats st = s->run(p, labels, shipped_schedule(), 3);
    ASSERT_TRUE(st.ok()) << name;
    int sampled = 0;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (p.state[i] == CellState::Fixed) {
        ASSERT_EQ(labels[i], Terrain::Unknown) << name << " cell " << i;
      } else {
        ASSERT_GE(sampled_index(labels[i]), 0) << name << " cell " << i;
        ++sampled;
      }
    }
    EXPECT_EQ(st.sampled_cells, sampled) << name;
    EXPECT_EQ(st.sweeps, shipped_schedule().sweeps) << name;
  }
}

TEST(MrfSamplers, FixedSeedRepeatsAndOtherSeedDiffers) {
  const Problem& p = real_problem();
  for (const char* name : kVariants) {
    for (const int threads : {1, 2}) {
      const auto s = make_sampler(name, config_for(threads));
      std::vector<Terrain> a(p.state.size(), Terrain::Unknown);
      std::vector<Terrain> b(p.state.size(), Terrain::Unknown);
      std::vector<Terrain> c(p.state.size(), Terrain::Unknown);
      ASSERT_TRUE(s->run(p, a, shipped_schedule(), 42).ok());
      ASSERT_TRUE(s->run(p, b, shipped_schedule(), 42).ok());
      ASSERT_TRUE(s->run(p, c, shipped_schedule(), 43).ok());
      EXPECT_EQ(a, b) << name << " threads " << threads;
      EXPECT_NE(a, c) << name << " threads " << threads;
    }
  }
}

// The runs of a consensus (run_seed) must draw unrelated numbers in every variant. On NoData
// cells without neighbour weights each draw is uniform and independent of the others, so
// run 1's label at cell i matches run 0's at the next cell in storage order by chance only (a
// third): a stream that were run 0's shifted by one draw would match at every cell.
TEST(MrfSamplers, ConsensusRunsDrawUnrelatedNumbers) {
  Problem p;
  p.width = 64;
  p.height = 8;
  p.model = test::thesis_like_model();
  p.beta = 0.0F;
  p.beta_diag = 0.0F;
  p.state.assign(512, CellState::NoData);
  p.features.assign(1024, 0.0F);
  Schedule one;
  one.sweeps = 1;
  one.t_start = 1.0F;
  one.t_end = 1.0F;
  for (const char* name : kVariants) {
    const auto s = make_sampler(name, config_for(1));
    std::vector<Terrain> r0(512, Terrain::Unknown), r1(512, Terrain::Unknown);
    ASSERT_TRUE(s->run(p, r0, one, terrain::run_seed(7, 0)).ok());
    ASSERT_TRUE(s->run(p, r1, one, terrain::run_seed(7, 1)).ok());
    int shifted = 0, same = 0;
    for (std::size_t i = 0; i + 1 < 512; ++i) shifted += r1[i] == r0[i + 1] ? 1 : 0;
    for (std::size_t i = 0; i < 512; ++i) same += r1[i] == r0[i] ? 1 : 0;
    EXPECT_LT(shifted, 230) << name;  // chance: 170 +- 11
    EXPECT_LT(same, 230) << name;
  }
}

// Multicore and Production draw their random numbers by (seed, sweep, row or cell), so even
// the thread count does not change their labels.
TEST(MrfSamplers, ParallelVariantsIndependentOfThreadCount) {
  const Problem& p = real_problem();
  for (const char* name : {"multicore", "production"}) {
    std::vector<Terrain> reference;
    for (const int threads : {1, 2, 3, 5}) {
      const auto s = make_sampler(name, config_for(threads));
      std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
      ASSERT_TRUE(s->run(p, labels, shipped_schedule(), 9).ok());
      if (reference.empty()) {
        reference = labels;
      } else {
        EXPECT_EQ(labels, reference) << name << " threads " << threads;
      }
    }
  }
}

// SamplerConfig::pool_min_cells (mrf.pool_min_cells) chooses between the caller-only path and
// the pool: the run must take the path asked for (SampleStats::threads) and the labels must not
// depend on it.
TEST(MrfSamplers, ProductionPoolThresholdChoosesThePathAndNotTheLabels) {
  const Problem& p = real_problem();
  const int cells = p.width * p.height;
  struct Case {
    int threads;
    int pool_min_cells;
    int expected_threads;
  };
  const Case cases[] = {{2, 0, 2}, {2, cells, 2}, {2, cells + 1, 1}, {3, 4096, 3}, {1, 0, 1}};
  std::vector<Terrain> reference;
  for (const Case& c : cases) {
    SamplerConfig config = config_for(c.threads);
    config.pool_min_cells = c.pool_min_cells;
    const auto s = make_sampler("production", config);
    std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
    const SampleStats st = s->run(p, labels, shipped_schedule(), 9);
    ASSERT_TRUE(st.ok());
    EXPECT_EQ(st.threads, c.expected_threads) << "threads " << c.threads << ", pool_min_cells " << c.pool_min_cells;
    if (reference.empty()) {
      reference = labels;
    } else {
      EXPECT_EQ(labels, reference) << "threads " << c.threads << ", pool_min_cells " << c.pool_min_cells;
    }
  }
}

// The frozen shortcut of the production kernel skips the exponentials and random numbers of
// sites whose draw can give only one label: it must change nothing but the time. Checked on the
// real scan on the pooled path (60 m) and the caller-only path (20 m), where it must also fire
// often enough to matter: it is what makes the 20 m grid 20x faster than Basic.
TEST(MrfSamplers, ProductionFrozenShortcutChangesNoLabel) {
  static const Problem small = test::pipeline_scan_problem(
      test::data("semantickitti/sequences/00/velodyne/000000.bin"), 20.0);
  // A schedule that heats up (0.05 -> 1.9 over 20 sweeps): frozen rows must not be skipped.
  Schedule heating = shipped_schedule();
  heating.t_start = 0.05F;
  heating.t_end = 0.05F;
  heating.cooling = 1.2F;
  for (const Problem* p : {&real_problem(), &small}) {
    for (const int threads : {1, 2}) {
      SamplerConfig full = config_for(threads);
      full.frozen_shortcut = false;
      const auto exact = make_sampler("production", full);
      const auto fast = make_sampler("production", config_for(threads));
      for (const std::uint64_t seed : {3ULL, 4ULL}) {
        for (const bool heats : {false, true}) {
          const Schedule schedule = heats ? heating : shipped_schedule();
          std::vector<Terrain> a(p->state.size(), Terrain::Unknown);
          std::vector<Terrain> b(p->state.size(), Terrain::Unknown);
          const SampleStats sa = exact->run(*p, a, schedule, seed);
          const SampleStats sb = fast->run(*p, b, schedule, seed);
          ASSERT_TRUE(sa.ok() && sb.ok());
          EXPECT_EQ(a, b) << p->width << " cells wide, threads " << threads << ", seed " << seed
                          << (heats ? ", heating" : "");
          EXPECT_EQ(sa.sweeps, sb.sweeps);
          EXPECT_EQ(sa.changes_last_sweep, sb.changes_last_sweep);
          EXPECT_EQ(sa.frozen_updates, 0);
          const double updates = static_cast<double>(sb.sweeps) * sb.sampled_cells;
          EXPECT_LE(static_cast<double>(sb.frozen_updates), updates);
          if (!heats) {
            EXPECT_GT(static_cast<double>(sb.frozen_updates), 0.25 * updates)
                << p->width << " cells wide: " << sb.frozen_updates << " of " << updates;
          }
        }
      }
    }
  }
}

TEST(MrfSamplers, WarmStartKeepsValidLabelsAndReplacesOthers) {
  const Problem p = single_obstacle_problem();
  Schedule s = shipped_schedule();
  s.sweeps = 0;
  for (const char* name : kVariants) {
    const auto sampler = make_sampler(name, config_for(2));
    std::vector<Terrain> labels(400, Terrain::Rough);
    labels[5] = Terrain::Unknown;
    s.warm_start = true;
    ASSERT_TRUE(sampler->run(p, labels, s, 1).ok());
    EXPECT_EQ(labels[4], Terrain::Rough) << name;
    EXPECT_EQ(labels[5], Terrain::Street) << name;  // least feature energy
    s.warm_start = false;
    ASSERT_TRUE(sampler->run(p, labels, s, 1).ok());
    EXPECT_EQ(labels[4], Terrain::Street) << name;
    EXPECT_EQ(labels[10 * 20 + 9], Terrain::Obstacle) << name;
  }
}

TEST(MrfSamplers, StoppingRuleEndsRunOnFewChanges) {
  const Problem& p = real_problem();
  Schedule s = shipped_schedule();
  s.sweeps = 50;
  s.stop_change_fraction = 0.05F;
  for (const char* name : kVariants) {
    const auto sampler = make_sampler(name, config_for(2));
    std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
    const SampleStats st = sampler->run(p, labels, s, 5);
    ASSERT_TRUE(st.ok()) << name;
    EXPECT_TRUE(st.stopped_early) << name;
    EXPECT_LT(st.sweeps, 50) << name;
    EXPECT_LT(st.changes_last_sweep, 0.05 * st.sampled_cells) << name;
  }
}

// The schedule of thesis 2.9: sweep s (from 0) runs at max(t_end, t_start * cooling^s), so the
// first sweep is at t_start and the last ones at t_end.
TEST(MrfSamplers, TemperatureScheduleStartsAtTStartAndStopsAtTEnd) {
  Schedule s;
  s.t_start = 1.0F;
  s.cooling = 0.5F;
  s.t_end = 0.1F;
  EXPECT_DOUBLE_EQ(temperature(s, 0), 1.0);
  EXPECT_DOUBLE_EQ(temperature(s, 1), 0.5);
  EXPECT_DOUBLE_EQ(temperature(s, 3), 0.125);
  EXPECT_DOUBLE_EQ(temperature(s, 4), static_cast<double>(0.1F));  // clamped
  EXPECT_DOUBLE_EQ(temperature(s, 40), static_cast<double>(0.1F));
  const Schedule shipped = shipped_schedule();
  EXPECT_DOUBLE_EQ(temperature(shipped, 0), static_cast<double>(shipped.t_start));
}

// "Fewer than" stop_change_fraction of the cells: on one cell, cold, warm-started on the wrong
// label with the fraction 1, the first sweep changes 1 of 1 (not fewer than 1: go on), the
// second 0 (stop): two sweeps exactly, in every variant.
TEST(MrfSamplers, StoppingRuleStopsOnFewerChangesNotOnAsMany) {
  Problem p;
  p.width = 1;
  p.height = 1;
  p.model = test::thesis_like_model();
  p.state.assign(1, CellState::Data);
  p.features = {0.01F, 0.04F};  // a street cell
  Schedule s;
  s.sweeps = 5;
  s.t_start = s.t_end = 0.01F;
  s.cooling = 1.0F;
  s.warm_start = true;
  s.stop_change_fraction = 1.0F;
  for (const char* name : kVariants) {
    const auto sampler = make_sampler(name, config_for(1));
    std::vector<Terrain> labels(1, Terrain::Rough);
    const SampleStats st = sampler->run(p, labels, s, 3);
    ASSERT_TRUE(st.ok()) << name;
    EXPECT_EQ(labels[0], Terrain::Street) << name;
    EXPECT_EQ(st.sweeps, 2) << name;
    EXPECT_TRUE(st.stopped_early) << name;
    EXPECT_EQ(st.changes_last_sweep, 0) << name;
  }
}

// The synchronous update is not a Gibbs sampler: on a chequerboard of two labels without data,
// every site sees its 4 axis neighbours (weight beta each) of the other label and its 4
// diagonal ones (beta_diag) of its own, so at low temperature all sites flip together and the
// chequerboard comes back every second sweep; sequential and colour-ordered Gibbs dissolve it.
TEST(MrfSamplers, MulticoreIsSynchronousNotGibbs) {
  Problem p;
  p.width = 16;
  p.height = 16;
  p.model = test::thesis_like_model();
  p.state.assign(256, CellState::NoData);
  p.features.assign(512, 0.0F);
  std::vector<Terrain> start(256);
  for (int i = 0; i < 256; ++i) {
    start[static_cast<std::size_t>(i)] = ((i % 16 + i / 16) % 2 == 0) ? Terrain::Street : Terrain::Rough;
  }
  Schedule s;
  s.sweeps = 20;
  s.t_start = 0.05F;
  s.t_end = 0.05F;
  s.warm_start = true;
  const double board = total_energy(p, start);
  for (const char* name : kVariants) {
    const auto sampler = make_sampler(name, config_for(2, true));
    std::vector<Terrain> labels = start;
    const SampleStats st = sampler->run(p, labels, s, 1);
    ASSERT_TRUE(st.ok());
    if (std::string(name) == "multicore") {
      EXPECT_EQ(labels, start) << "an even number of synchronous sweeps restores the board";
      EXPECT_EQ(st.changes_last_sweep, 256);
      EXPECT_DOUBLE_EQ(st.energy, board);
    } else {
      EXPECT_LT(st.energy, board - 100.0) << name;
    }
  }
}

struct RunFigures {
  double energy_mean = 0.0;
  double energy_sd = 0.0;
  std::vector<std::vector<Terrain>> labels;
};

RunFigures run_seeds(const char* name, const Problem& p, int seeds) {
  const auto s = make_sampler(name, config_for(2, true));
  RunFigures f;
  double sum = 0.0;
  double sum2 = 0.0;
  for (int k = 1; k <= seeds; ++k) {
    std::vector<Terrain> labels(p.state.size(), Terrain::Unknown);
    const SampleStats st = s->run(p, labels, shipped_schedule(), static_cast<std::uint64_t>(k) * 1000);
    EXPECT_TRUE(st.ok());
    sum += st.energy;
    sum2 += st.energy * st.energy;
    f.labels.push_back(std::move(labels));
  }
  f.energy_mean = sum / seeds;
  f.energy_sd = std::sqrt(std::max(0.0, sum2 / seeds - f.energy_mean * f.energy_mean));
  return f;
}

// Mean fraction of the cells in state `which` whose labels differ, over all pairs of runs
// (a, b) (distinct seeds when a and b are the same variant).
double disagreement(const Problem& p, const RunFigures& a, const RunFigures& b, bool same,
                    CellState which = CellState::Data) {
  double total = 0.0;
  int pairs = 0;
  int cells = 0;
  for (const CellState s : p.state) cells += s == which ? 1 : 0;
  for (std::size_t i = 0; i < a.labels.size(); ++i) {
    for (std::size_t j = same ? i + 1 : 0; j < b.labels.size(); ++j) {
      int diff = 0;
      for (std::size_t c = 0; c < p.state.size(); ++c) {
        diff += (p.state[c] == which && a.labels[i][c] != b.labels[j][c]) ? 1 : 0;
      }
      total += static_cast<double>(diff) / cells;
      ++pairs;
    }
  }
  return total / pairs;
}

// How far the synchronous Multicore update lands from the exact samplers on a real scan
// (KITTI 00 scan 0, 100 m grid, shipped schedule), figures quoted in docs/mrf.md.
TEST(MrfSamplers, MulticoreLandsCloseToExactSamplersOnRealScan) {
  const Problem& p = real_problem();
  constexpr int kSeeds = 6;
  const RunFigures feature = run_seeds("feature", p, kSeeds);
  const RunFigures production = run_seeds("production", p, kSeeds);
  const RunFigures multicore = run_seeds("multicore", p, kSeeds);
  const double ff = disagreement(p, feature, feature, true);
  const double fp = disagreement(p, feature, production, false);
  const double fm = disagreement(p, feature, multicore, false);
  const double mm = disagreement(p, multicore, multicore, true);
  const double ff_n = disagreement(p, feature, feature, true, CellState::NoData);
  const double fp_n = disagreement(p, feature, production, false, CellState::NoData);
  const double fm_n = disagreement(p, feature, multicore, false, CellState::NoData);
  int data = 0;
  int nodata = 0;
  for (const CellState c : p.state) {
    data += c == CellState::Data ? 1 : 0;
    nodata += c == CellState::NoData ? 1 : 0;
  }
  std::printf("%d Data and %d NoData cells, %d seeds per variant\n", data, nodata, kSeeds);
  std::printf("energy: feature %.1f +- %.1f, production %.1f +- %.1f, multicore %.1f +- %.1f\n",
              feature.energy_mean, feature.energy_sd, production.energy_mean, production.energy_sd,
              multicore.energy_mean, multicore.energy_sd);
  std::printf("Data cells differing: feature-feature %.4f, feature-production %.4f, "
              "feature-multicore %.4f, multicore-multicore %.4f\n", ff, fp, fm, mm);
  std::printf("NoData cells differing: feature-feature %.4f, feature-production %.4f, "
              "feature-multicore %.4f\n", ff_n, fp_n, fm_n);
  // The exact samplers agree with each other as well as with themselves (same distribution).
  EXPECT_LT(std::abs(feature.energy_mean - production.energy_mean),
            3.0 * (feature.energy_sd + production.energy_sd));
  EXPECT_LT(fp, 1.2 * ff + 0.002);
  EXPECT_LT(fp_n, 1.2 * ff_n + 0.002);
  // Multicore lands close but measurably off: its final energy is higher than the exact
  // samplers' by more than their seed-to-seed spread, yet within 5 %, and its labels differ
  // from theirs hardly more than theirs differ among seeds.
  EXPECT_GT(multicore.energy_mean, feature.energy_mean + 2.0 * feature.energy_sd);
  EXPECT_LT(multicore.energy_mean - feature.energy_mean, 0.05 * std::abs(feature.energy_mean));
  EXPECT_LT(fm, 1.5 * ff + 0.01);
}

}  // namespace
}  // namespace terraind::mrf
