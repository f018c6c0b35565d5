// Basic, Feature and Production sample exactly the Gibbs distribution exp(-E/T)/Z of the MRF
// (energy.hpp: each neighbour pair counted once): on a 3x3 grid, all 3^9 labellings are
// enumerated, and the empirical distribution of the chain (one sample per sweep after burn-in)
// must lie within sampling noise of the exact one in total variation, while the distribution
// with every pair counted twice (the classic mistake) lies far outside it.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>
#include <cmath>
#include <limits>
#include <cstdint>
#include <memory>
#include <vector>

#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"

namespace terraind::mrf {
namespace {

// A hand-made model and features: weak coupling so that the distribution spreads over many
// labellings; Data and NoData cells mixed (corners and centre without data).
Problem small_problem(bool with_fixed) {
  Problem p;
  p.width = 3;
  p.height = 3;
  p.alpha = 0.4F;
  p.beta = 0.35F;
  p.beta_diag = 0.35F / 1.41421356F;
  p.model.num_features = 2;
  const auto set = [&p](Terrain t, float m0, float s0, float m1, float s1) {
    const auto l = static_cast<std::size_t>(t);
    p.model.mean[l] = {m0, m1};
    p.model.stddev[l] = {s0, s1};
  };
  set(Terrain::Street, 0.02F, 0.03F, 0.05F, 0.08F);
  set(Terrain::Rough, 0.06F, 0.05F, 0.2F, 0.2F);
  set(Terrain::Obstacle, 0.2F, 0.2F, 0.9F, 0.7F);
  using S = CellState;
  p.state = {S::NoData, S::Data, S::NoData, S::Data, S::NoData, S::Data, S::NoData, S::Data, S::Data};
  if (with_fixed) p.state[2] = S::Fixed;
  p.features = {0, 0, 0.03F, 0.08F, 0, 0, 0.05F, 0.15F, 0, 0, 0.08F, 0.3F, 0, 0, 0.12F, 0.6F,
                0.04F, 0.12F};
  return p;
}

// The same with Rough and Obstacle as two-component mixtures (FeatureModel::components).
Problem mixture_problem(bool with_fixed) {
  Problem p = small_problem(with_fixed);
  const auto set = [&p](Terrain t, std::size_t c, float w, float m0, float s0, float m1, float s1) {
    const auto l = static_cast<std::size_t>(t);
    p.model.components[l] = 2;
    p.model.mixture[l][c].weight = w;
    p.model.mixture[l][c].mean = {m0, m1};
    p.model.mixture[l][c].stddev = {s0, s1};
  };
  set(Terrain::Rough, 0, 0.6F, 0.04F, 0.03F, 0.12F, 0.1F);
  set(Terrain::Rough, 1, 0.4F, 0.1F, 0.05F, 0.35F, 0.2F);
  set(Terrain::Obstacle, 0, 0.3F, 0.05F, 0.05F, 0.2F, 0.2F);
  set(Terrain::Obstacle, 1, 0.7F, 0.3F, 0.2F, 1.2F, 0.6F);
  return p;
}

// The same with labels carried over from an earlier scan (Problem::carried, thesis 4.5) on
// three of the four NoData cells, one on a Data cell (which must have no effect) and none on
// the fourth NoData cell.
Problem carried_problem(bool with_fixed) {
  Problem p = small_problem(with_fixed);
  p.carried.assign(9, Terrain::Unknown);
  p.carried[0] = Terrain::Obstacle;
  p.carried[4] = Terrain::Street;
  p.carried[6] = Terrain::Rough;
  p.carried[1] = Terrain::Obstacle;  // a Data cell: its features decide, not the memory
  p.carry_weight = 0.9F;
  return p;
}

// The same with trails of moving objects (Problem::trail_prior, eq. 6.6-6.7): values on most
// cells, large enough to turn Rough pairs repulsive (I > 1) in places.
Problem trail_problem(bool with_fixed) {
  Problem p = small_problem(with_fixed);
  p.beta = 0.6F;
  p.beta_diag = 0.6F / 1.41421356F;
  p.trail_prior = {0.0F, 1.5F, 0.7F, 2.0F, 0.0F, 1.0F, 0.3F, 0.0F, 2.5F};
  return p;
}

// Enumerates the labellings of the sampled cells. index = sum_i li * 3^(rank of cell i).
struct Enumeration {
  std::vector<int> sampled;  // cell indices
  std::size_t states = 1;
};
Enumeration enumerate(const Problem& p) {
  Enumeration e;
  for (int i = 0; i < p.width * p.height; ++i) {
    if (p.state[static_cast<std::size_t>(i)] != CellState::Fixed) {
      e.sampled.push_back(i);
      e.states *= 3;
    }
  }
  return e;
}
void labels_of(const Enumeration& e, std::size_t index, std::vector<Terrain>& labels) {
  for (const int c : e.sampled) {
    labels[static_cast<std::size_t>(c)] = kSampledLabels[index % 3];
    index /= 3;
  }
}
std::size_t index_of(const Enumeration& e, const std::vector<Terrain>& labels) {
  std::size_t index = 0;
  std::size_t scale = 1;
  for (const int c : e.sampled) {
    index += static_cast<std::size_t>(sampled_index(labels[static_cast<std::size_t>(c)])) * scale;
    scale *= 3;
  }
  return index;
}

// exp(-(E_pairs * pair_factor + E_unary) / T) / Z over all labellings.
std::vector<double> exact(const Problem& p, const Enumeration& e, double t, double pair_factor) {
  std::vector<Terrain> labels(9, Terrain::Unknown);
  std::vector<double> prob(e.states);
  Problem no_unary = p;
  no_unary.alpha = 0.0F;
  no_unary.carried.clear();
  double z = 0.0;
  for (std::size_t s = 0; s < e.states; ++s) {
    labels_of(e, s, labels);
    const double pairs = total_energy(no_unary, labels);
    const double unary = total_energy(p, labels) - pairs;
    prob[s] = std::exp(-(pair_factor * pairs + unary) / t);
    z += prob[s];
  }
  for (double& v : prob) v /= z;
  return prob;
}

double total_variation(const std::vector<double>& a, const std::vector<double>& b) {
  double tv = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) tv += std::abs(a[i] - b[i]);
  return 0.5 * tv;
}

// Total variation of an empirical distribution of n independent draws from p: the noise floor
// of the comparison, found by drawing (inverse CDF, SplitMix64).
double iid_total_variation(const std::vector<double>& p, int n) {
  std::vector<double> cdf(p.size());
  double acc = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) cdf[i] = (acc += p[i]);
  std::vector<double> counts(p.size(), 0.0);
  SplitMix64 rng(12345);
  for (int k = 0; k < n; ++k) {
    const double u = rng.uniform() * acc;
    const auto it = std::upper_bound(cdf.begin(), cdf.end(), u);
    counts[std::min(static_cast<std::size_t>(it - cdf.begin()), p.size() - 1)] += 1.0 / n;
  }
  return total_variation(counts, p);
}

struct Run {
  std::vector<double> empirical;
  double samples = 0;
};

// The chain: one call of one sweep per sample (warm start from the previous state), every call
// with a fresh seed, so each call is one Gibbs sweep of the sampler's own code.
Run run_chain(Sampler& sampler, const Problem& p, const Enumeration& e, double t, int burn_in,
              int samples) {
  Schedule s;
  s.sweeps = 1;
  s.t_start = static_cast<float>(t);
  s.t_end = static_cast<float>(t);
  s.cooling = 1.0F;
  s.warm_start = true;
  std::vector<Terrain> labels(9, Terrain::Unknown);
  Run r;
  r.empirical.assign(e.states, 0.0);
  for (int k = 0; k < burn_in + samples; ++k) {
    const SampleStats st = sampler.run(p, labels, s, mix64(0xB5u + static_cast<std::uint64_t>(k)));
    EXPECT_TRUE(st.ok()) << to_string(st.status);
    if (k >= burn_in) r.empirical[index_of(e, labels)] += 1.0;
  }
  for (double& v : r.empirical) v /= samples;
  r.samples = samples;
  return r;
}

void check_sampler(Sampler& sampler, bool with_fixed, double t, int samples, bool mixture = false,
                   Problem (*make)(bool) = nullptr) {
  const Problem p = make != nullptr ? make(with_fixed)
                    : mixture       ? mixture_problem(with_fixed)
                                    : small_problem(with_fixed);
  const Enumeration e = enumerate(p);
  const std::vector<double> target = exact(p, e, t, 1.0);
  const std::vector<double> double_counted = exact(p, e, t, 2.0);
  const Run r = run_chain(sampler, p, e, t, 200, samples);
  const double tv = total_variation(r.empirical, target);
  // Consecutive sweeps are correlated, so the chain's noise exceeds that of independent draws
  // of the same number; with this weak coupling the chain mixes within a sweep or two
  // (measured: chain TV / independent TV = 0.97-1.01), and a factor 1.3 leaves room for that.
  const double tv_iid = iid_total_variation(target, samples);
  const double bound = 1.3 * tv_iid;
  const double tv_wrong = total_variation(target, double_counted);
  SCOPED_TRACE(std::string(sampler.name()));
  EXPECT_LT(tv, bound) << "states " << e.states << ", samples " << samples;
  // The test has power: the double-counted distribution is far outside the bound.
  EXPECT_GT(tv_wrong, 2.0 * bound);
  std::printf(
      "[ %-10s ] %zu states, T=%.1f, %d samples: TV %.4f (independent draws %.4f), bound %.4f, "
      "TV(pairs twice) %.4f\n",
      std::string(sampler.name()).c_str(), e.states, t, samples, tv, tv_iid, bound, tv_wrong);
}

constexpr int kSamples = 150000;

TEST(MrfBruteForce, BasicSamplesGibbsDistribution) {
  BasicSampler s;
  check_sampler(s, false, 1.0, kSamples);
}

TEST(MrfBruteForce, FeatureSamplesGibbsDistribution) {
  FeatureSampler s;
  check_sampler(s, false, 1.0, kSamples);
}

TEST(MrfBruteForce, ProductionSamplesGibbsDistribution) {
  SamplerConfig c;
  c.threads = 1;
  ProductionSampler s(c);
  check_sampler(s, false, 1.0, kSamples);
}

TEST(MrfBruteForce, ProductionWithFixedCellAndHotter) {
  SamplerConfig c;
  c.threads = 1;
  ProductionSampler s(c);
  check_sampler(s, true, 2.0, kSamples);
}

// The production sampler's labels do not depend on the thread count (counter-based random
// numbers, barrier per colour), so its 2-thread chain is the 1-thread chain tested above.
TEST(MrfBruteForce, ProductionChainIndependentOfThreads) {
  SamplerConfig c1;
  c1.threads = 1;
  SamplerConfig c2;
  c2.threads = 2;
  ProductionSampler one(c1);
  ProductionSampler two(c2);
  const Problem p = small_problem(true);
  Schedule s;
  s.sweeps = 1;
  s.t_start = s.t_end = 2.0F;
  s.warm_start = true;
  std::vector<Terrain> a(9, Terrain::Unknown);
  std::vector<Terrain> b(9, Terrain::Unknown);
  for (std::uint64_t k = 0; k < 500; ++k) {
    ASSERT_TRUE(one.run(p, a, s, mix64(k)).ok());
    ASSERT_TRUE(two.run(p, b, s, mix64(k)).ok());
    ASSERT_EQ(a, b) << "call " << k;
  }
}

// Mixture labels: the exact distribution comes from feature_energy's density (double), the
// samplers' from their float log-sum-exp coefficients.
TEST(MrfBruteForce, BasicSamplesGibbsDistributionWithMixtures) {
  BasicSampler s;
  check_sampler(s, false, 1.0, kSamples, true);
}

TEST(MrfBruteForce, ProductionSamplesGibbsDistributionWithMixtures) {
  SamplerConfig c;
  c.threads = 1;
  ProductionSampler s(c);
  check_sampler(s, true, 1.0, kSamples, true);
}

TEST(MrfBruteForce, BasicWithFixedCellAndHotter) {
  BasicSampler s;
  check_sampler(s, true, 2.0, kSamples);
}

// The carry-over term: every exact sampler follows it, and it matters (the distribution
// without it lies far outside the bound).
TEST(MrfBruteForce, BasicSamplesGibbsDistributionWithCarriedLabels) {
  BasicSampler s;
  check_sampler(s, false, 1.0, kSamples, false, carried_problem);
}

TEST(MrfBruteForce, FeatureSamplesGibbsDistributionWithCarriedLabels) {
  FeatureSampler s;
  check_sampler(s, true, 1.0, kSamples, false, carried_problem);
}

TEST(MrfBruteForce, ProductionSamplesGibbsDistributionWithCarriedLabels) {
  SamplerConfig c;
  c.threads = 1;
  ProductionSampler s(c);
  check_sampler(s, false, 1.0, kSamples, false, carried_problem);
}

TEST(MrfBruteForce, CarriedLabelsChangeTheDistributionOnlyThroughNoDataCells) {
  const Problem with = carried_problem(false);
  Problem without = small_problem(false);
  const Enumeration e = enumerate(with);
  const double tv = total_variation(exact(with, e, 1.0, 1.0), exact(without, e, 1.0, 1.0));
  EXPECT_GT(tv, 2.0 * 1.3 * iid_total_variation(exact(with, e, 1.0, 1.0), kSamples));
  // A carried label on a Data cell alone changes nothing.
  without.carried.assign(9, Terrain::Unknown);
  without.carried[1] = Terrain::Obstacle;
  without.carry_weight = 5.0F;
  std::vector<Terrain> labels(9, Terrain::Street);
  EXPECT_DOUBLE_EQ(total_energy(without, labels), total_energy(small_problem(false), labels));
  // Bad carried input is refused.
  Problem bad = carried_problem(false);
  bad.carried.resize(8);
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadCarried);
  bad = carried_problem(false);
  bad.carry_weight = -1.0F;
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadCarried);
  bad = carried_problem(false);
  bad.carried[3] = static_cast<Terrain>(7);
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadCarried);
}

TEST(MrfBruteForce, BasicSamplesGibbsDistributionWithTrails) {
  BasicSampler s;
  check_sampler(s, false, 1.0, kSamples, false, trail_problem);
}

TEST(MrfBruteForce, FeatureSamplesGibbsDistributionWithTrails) {
  FeatureSampler s;
  check_sampler(s, true, 1.0, kSamples, false, trail_problem);
}

TEST(MrfBruteForce, ProductionSamplesGibbsDistributionWithTrails) {
  SamplerConfig c;
  c.threads = 1;
  ProductionSampler s(c);
  check_sampler(s, false, 1.0, kSamples, false, trail_problem);
  check_sampler(s, true, 1.0, kSamples, false, trail_problem);
}

TEST(MrfBruteForce, TrailsFavourStreetPairsAndPartRoughOnes) {
  const Problem with = trail_problem(false);
  Problem without = with;
  without.trail_prior.clear();
  // eq. 6.6 with the pair's mean: cells 0 and 1 (I 0 and 1.5), a 4-neighbour pair
  std::vector<Terrain> a(9, Terrain::Obstacle), b(9, Terrain::Obstacle);
  a[0] = a[1] = Terrain::Street;
  b[0] = b[1] = Terrain::Rough;
  const double w = with.beta;
  const double street_gain = (total_energy(with, a) - total_energy(without, a));
  const double rough_gain = (total_energy(with, b) - total_energy(without, b));
  EXPECT_NEAR(street_gain, -w * 0.75, 1e-6);  // -w (1 + 0.75) instead of -w
  EXPECT_NEAR(rough_gain, w * 0.75, 1e-6);    // -w (1 - 0.75)
  std::vector<Terrain> obstacle(9, Terrain::Obstacle);
  EXPECT_DOUBLE_EQ(total_energy(with, obstacle), total_energy(without, obstacle));
  // the distribution moves measurably
  const Enumeration e = enumerate(with);
  const double tv = total_variation(exact(with, e, 1.0, 1.0), exact(without, e, 1.0, 1.0));
  EXPECT_GT(tv, 2.0 * 1.3 * iid_total_variation(exact(with, e, 1.0, 1.0), kSamples));
  // bad priors are refused
  Problem bad = with;
  bad.trail_prior.resize(8);
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadPrior);
  bad = with;
  bad.trail_prior[2] = -0.5F;
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadPrior);
  bad = with;
  bad.trail_prior[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(validate(bad, 9), ProblemStatus::BadPrior);
}

}  // namespace
}  // namespace terraind::mrf
