// The MRF energy (energy.hpp, thesis eq. 4.3-4.5): pairs counted once in the total, each
// neighbour once in a site's conditional, and every sampler variant's conditional energies
// equal to the plain ones on random problems.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"

namespace terraind::mrf {
namespace {

Problem random_problem(std::mt19937& rng, int width, int height, int num_features) {
  std::uniform_real_distribution<float> u01(0.0F, 1.0F);
  Problem p;
  p.width = width;
  p.height = height;
  p.alpha = 0.2F + u01(rng);
  p.beta = 0.2F + u01(rng);
  p.beta_diag = p.beta * (0.3F + 0.7F * u01(rng));
  p.model.num_features = num_features;
  for (const Terrain t : kSampledLabels) {
    const auto l = static_cast<std::size_t>(t);
    for (int k = 0; k < num_features; ++k) {
      p.model.mean[l][static_cast<std::size_t>(k)] = u01(rng);
      p.model.stddev[l][static_cast<std::size_t>(k)] = 0.05F + 0.5F * u01(rng);
    }
  }
  const auto cells = static_cast<std::size_t>(width * height);
  p.state.resize(cells);
  p.features.resize(cells * static_cast<std::size_t>(num_features));
  for (std::size_t i = 0; i < cells; ++i) {
    const float r = u01(rng);
    p.state[i] = r < 0.15F ? CellState::Fixed : (r < 0.4F ? CellState::NoData : CellState::Data);
    for (int k = 0; k < num_features; ++k) {
      p.features[i * static_cast<std::size_t>(num_features) + static_cast<std::size_t>(k)] =
          1.2F * u01(rng) - 0.1F;
    }
  }
  return p;
}

std::vector<Terrain> random_labels(std::mt19937& rng, const Problem& p) {
  std::vector<Terrain> labels(p.state.size());
  std::uniform_int_distribution<int> pick(0, 2);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    labels[i] = p.state[i] == CellState::Fixed ? Terrain::Unknown
                                               : kSampledLabels[static_cast<std::size_t>(pick(rng))];
  }
  return labels;
}

TEST(MrfEnergy, TotalEnergyByHand) {
  // 3x1 grid: cells 0 and 1 Data, cell 2 NoData; labels Street, Street, Rough.
  Problem p;
  p.width = 3;
  p.height = 1;
  p.alpha = 0.5F;
  p.beta = 0.8F;
  p.beta_diag = 0.3F;
  p.model.num_features = 1;
  p.model.mean[1][0] = 0.0F;  // Street
  p.model.stddev[1][0] = 1.0F;
  p.model.mean[2][0] = 1.0F;  // Rough
  p.model.stddev[2][0] = 2.0F;
  p.model.mean[3][0] = 5.0F;  // Obstacle
  p.model.stddev[3][0] = 1.0F;
  p.state = {CellState::Data, CellState::Data, CellState::NoData};
  p.features = {1.0F, 2.0F, 100.0F};
  const std::vector<Terrain> l = {Terrain::Street, Terrain::Street, Terrain::Rough};
  const double log_norm = std::log(std::sqrt(2.0 * 3.14159265358979323846));
  // Pairs (0,1) equal: -0.8; (1,2) different: +0.8. Unary: 0.5 * ((1/2 + ln) + (4/2 + ln)).
  const double expected = -0.8 + 0.8 + 0.5 * (0.5 + log_norm + 2.0 + log_norm);
  constexpr double kTol = 1e-6;  // beta and alpha are floats
  EXPECT_NEAR(total_energy(p, l), expected, kTol);
  // Site energy of cell 1 as Street: two neighbours, one equal one different, + its unary.
  EXPECT_NEAR(site_energy(p, l, 1, 0, Terrain::Street), -0.8 + 0.8 + 0.5 * (2.0 + log_norm), kTol);
  // A Fixed cell contributes nothing to the total and +w to its neighbours' site energies.
  p.state[2] = CellState::Fixed;
  EXPECT_NEAR(total_energy(p, l), -0.8 + 0.5 * (0.5 + log_norm + 2.0 + log_norm), kTol);
  std::vector<Terrain> lf = l;
  lf[2] = Terrain::Unknown;
  EXPECT_NEAR(neighbour_energy(p, lf, 1, 0, Terrain::Street), -0.8 + 0.8, kTol);
  EXPECT_NEAR(neighbour_energy(p, lf, 1, 0, Terrain::Rough), 0.8 + 0.8, kTol);
}

// E(x with x_i = a) - E(x with x_i = b) = E_i(a) - E_i(b): the site energy counts each of its
// pairs once, exactly as the total energy does.
TEST(MrfEnergy, SiteEnergyIsConditionalOfTotalEnergy) {
  std::mt19937 rng(7);
  for (const auto& [w, h, carry] : {std::tuple{1, 1, false}, {1, 6, false}, {7, 1, false}, {5, 4, false},
                                    {9, 8, false}, {9, 8, true}, {1, 6, true}}) {
    Problem p = random_problem(rng, w, h, 2);
    if (carry) {  // labels carried over (thesis 4.5) on every cell, Unknown on some
      p.carried.resize(p.state.size());
      for (std::size_t i = 0; i < p.carried.size(); ++i) p.carried[i] = static_cast<Terrain>(i % 4);
      p.carry_weight = 0.7F;
    }
    std::vector<Terrain> labels = random_labels(rng, p);
    for (int iy = 0; iy < h; ++iy) {
      for (int ix = 0; ix < w; ++ix) {
        const auto i = static_cast<std::size_t>(iy * w + ix);
        if (p.state[i] == CellState::Fixed) continue;
        const Terrain keep = labels[i];
        double total[3];
        double site[3];
        for (int li = 0; li < 3; ++li) {
          labels[i] = kSampledLabels[static_cast<std::size_t>(li)];
          total[li] = total_energy(p, labels);
          site[li] = site_energy(p, labels, ix, iy, labels[i]);
        }
        labels[i] = keep;
        for (int li = 1; li < 3; ++li) {
          EXPECT_NEAR(total[li] - total[0], site[li] - site[0], 1e-9) << w << "x" << h << " cell " << i;
        }
      }
    }
  }
}

// The four variants, for problems up to 64x64 cells.
std::vector<std::unique_ptr<Sampler>> all_variants() {
  SamplerConfig config;
  config.max_width = 64;
  config.max_height = 64;
  config.threads = 2;
  std::vector<std::unique_ptr<Sampler>> samplers;
  for (const char* name : {"basic", "feature", "multicore", "production"}) {
    samplers.push_back(make_sampler(name, config));
    EXPECT_NE(samplers.back(), nullptr) << name;
  }
  return samplers;
}

// Every variant's conditional energy differences equal Basic's (the plain site energy).
void expect_same_conditionals(const std::vector<std::unique_ptr<Sampler>>& samplers, const Problem& p,
                              const std::vector<Terrain>& labels) {
  const std::size_t n = labels.size() * 3;
  std::vector<double> reference(n);
  ASSERT_EQ(samplers[0]->conditional_energies(p, labels, reference), ProblemStatus::Ok);
  for (std::size_t s = 1; s < samplers.size(); ++s) {
    std::vector<double> e(n);
    ASSERT_EQ(samplers[s]->conditional_energies(p, labels, e), ProblemStatus::Ok);
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (p.state[i] == CellState::Fixed) continue;
      for (int li = 1; li < 3; ++li) {
        const double want = reference[3 * i + static_cast<std::size_t>(li)] - reference[3 * i];
        const double got = e[3 * i + static_cast<std::size_t>(li)] - e[3 * i];
        ASSERT_NEAR(got, want, 1e-4 * std::max(1.0, std::abs(want)))
            << samplers[s]->name() << " " << p.width << "x" << p.height << " cell " << i << " label " << li;
      }
    }
  }
}

TEST(MrfEnergy, AllVariantsHaveTheSameConditionalEnergies) {
  std::mt19937 rng(11);
  const auto samplers = all_variants();
  for (const auto& [w, h, nf] : {std::tuple{1, 1, 1}, {2, 3, 2}, {3, 3, 2}, {17, 9, 3},
                                 {40, 33, 2}, {64, 64, 4}, {1, 37, 1}, {37, 2, 8}, {9, 11, kMaxFeatures}}) {
    const Problem p = random_problem(rng, w, h, nf);
    expect_same_conditionals(samplers, p, random_labels(rng, p));
  }
}

// The same with a trail prior (Problem::trail_prior, eq. 6.6) on a random share of the cells:
// the production kernel's vector path for it against the plain site energy; and the site
// energies still are the total energy's differences (each pair once, the pair's mean).
TEST(MrfEnergy, AllVariantsHaveTheSameConditionalEnergiesWithTrails) {
  std::mt19937 rng(13);
  const auto samplers = all_variants();
  std::uniform_real_distribution<float> value(0.0F, 3.0F);
  std::bernoulli_distribution on(0.4);
  for (const auto& [w, h, nf] : {std::tuple{1, 1, 1}, {3, 3, 2}, {17, 9, 3}, {40, 33, 2}, {64, 64, 4}}) {
    Problem p = random_problem(rng, w, h, nf);
    p.trail_prior.resize(p.state.size());
    for (float& v : p.trail_prior) v = on(rng) ? value(rng) : 0.0F;
    std::vector<Terrain> labels = random_labels(rng, p);
    expect_same_conditionals(samplers, p, labels);
    for (int i = 0; i < w * h; ++i) {
      const auto iu = static_cast<std::size_t>(i);
      if (p.state[iu] == CellState::Fixed) continue;
      const int ix = i % w, iy = i / w;
      const Terrain keep = labels[iu];
      labels[iu] = Terrain::Street;
      const double total_street = total_energy(p, labels);
      labels[iu] = Terrain::Rough;
      const double total_rough = total_energy(p, labels);
      labels[iu] = keep;
      EXPECT_NEAR(total_rough - total_street,
                  site_energy(p, labels, ix, iy, Terrain::Rough) - site_energy(p, labels, ix, iy, Terrain::Street), 1e-6);
    }
  }
}

// The same with carried labels (Problem::carried) on a random share of the cells.
TEST(MrfEnergy, AllVariantsHaveTheSameConditionalEnergiesWithCarriedLabels) {
  std::mt19937 rng(12);
  const auto samplers = all_variants();
  std::uniform_int_distribution<int> code(0, 3);
  for (const auto& [w, h, nf] : {std::tuple{1, 1, 1}, {3, 3, 2}, {17, 9, 3}, {40, 33, 2}, {64, 64, 4}}) {
    Problem p = random_problem(rng, w, h, nf);
    p.carried.resize(p.state.size());
    for (Terrain& t : p.carried) t = static_cast<Terrain>(code(rng));
    p.carry_weight = 1.3F;
    expect_same_conditionals(samplers, p, random_labels(rng, p));
    // ... and the term is there: a NoData cell's conditional differs by carry_weight between
    // its carried label and another one, beyond the neighbourhood term.
    const std::vector<Terrain> labels = random_labels(rng, p);
    for (int i = 0; i < w * h; ++i) {
      const auto iu = static_cast<std::size_t>(i);
      if (p.state[iu] != CellState::NoData || sampled_index(p.carried[iu]) < 0) continue;
      const Terrain other = p.carried[iu] == Terrain::Street ? Terrain::Rough : Terrain::Street;
      const int ix = i % w, iy = i / w;
      EXPECT_NEAR((site_energy(p, labels, ix, iy, other) - neighbour_energy(p, labels, ix, iy, other)) -
                      (site_energy(p, labels, ix, iy, p.carried[iu]) -
                       neighbour_energy(p, labels, ix, iy, p.carried[iu])),
                  1.3, 1e-6);
    }
  }
}

// Gives each sampled label a mixture of `components` Gaussians (random weights summing to 1).
void add_mixtures(std::mt19937& rng, Problem& p, int components) {
  std::uniform_real_distribution<float> u01(0.0F, 1.0F);
  for (const Terrain t : kSampledLabels) {
    const auto l = static_cast<std::size_t>(t);
    p.model.components[l] = components;
    float total = 0.0F;
    for (int c = 0; c < components; ++c) {
      MixtureComponent& m = p.model.mixture[l][static_cast<std::size_t>(c)];
      m.weight = 0.1F + u01(rng);
      total += m.weight;
      for (int k = 0; k < p.model.num_features; ++k) {
        m.mean[static_cast<std::size_t>(k)] = u01(rng);
        m.stddev[static_cast<std::size_t>(k)] = 0.05F + 0.5F * u01(rng);
      }
    }
    for (int c = 0; c < components; ++c) p.model.mixture[l][static_cast<std::size_t>(c)].weight /= total;
  }
}

// -log of a label's density at f (its Gaussian, or its mixture), from the normal densities
// themselves, over the measured (non-NaN) features only, + the label's bias.
double density_energy(const Problem& p, const float* f, Terrain t) {
  const double pi = 3.14159265358979323846;
  auto normal = [pi](double x, double mu, double sd) {
    return std::exp(-0.5 * (x - mu) * (x - mu) / (sd * sd)) / (std::sqrt(2.0 * pi) * sd);
  };
  const auto l = static_cast<std::size_t>(t);
  const auto nf = static_cast<std::size_t>(p.model.num_features);
  double density = 0.0;
  if (p.model.components[l] <= 1) {
    density = 1.0;
    for (std::size_t k = 0; k < nf; ++k) {
      if (!std::isnan(f[k])) density *= normal(f[k], p.model.mean[l][k], p.model.stddev[l][k]);
    }
  } else {
    for (std::size_t m = 0; m < static_cast<std::size_t>(p.model.components[l]); ++m) {
      const MixtureComponent& mc = p.model.mixture[l][m];
      double d = mc.weight;
      for (std::size_t k = 0; k < nf; ++k) {
        if (!std::isnan(f[k])) d *= normal(f[k], mc.mean[k], mc.stddev[k]);
      }
      density += d;
    }
  }
  double missing = 0.0;  // FeatureModel::unmeasured
  for (std::size_t k = 0; k < nf; ++k) {
    const double rate = p.model.unmeasured[l][k];
    if (rate > 0.0) missing -= std::log(std::isnan(f[k]) ? rate : 1.0 - rate);
  }
  return -std::log(density) + p.model.bias[l] + missing;
}

// The plain energy and the samplers' coefficients against density_energy on every Data cell.
void expect_energies_are_the_density(const Problem& p) {
  const UnaryCoefficients c = unary_coefficients(p);
  const int nf = p.model.num_features;
  for (std::size_t cell = 0; cell < p.state.size(); ++cell) {
    if (p.state[cell] != CellState::Data) continue;
    const float* f = p.features.data() + cell * static_cast<std::size_t>(nf);
    for (int li = 0; li < 3; ++li) {
      const Terrain t = kSampledLabels[static_cast<std::size_t>(li)];
      const double want = density_energy(p, f, t);
      EXPECT_NEAR(feature_energy(p, static_cast<int>(cell), t), want, 1e-9 * std::max(1.0, std::abs(want)))
          << cell << " " << li;
      EXPECT_NEAR(unary_energy(c, f, li) / p.alpha, want, 1e-4 * std::max(1.0, std::abs(want))) << cell << " " << li;
    }
  }
}

// Marks about a third of the Data cells' features as not measured (NaN), some cells wholly.
void drop_features(std::mt19937& rng, Problem& p) {
  std::uniform_real_distribution<float> u01(0.0F, 1.0F);
  const auto nf = static_cast<std::size_t>(p.model.num_features);
  for (std::size_t i = 0; i < p.state.size(); ++i) {
    const bool all = u01(rng) < 0.1F;
    for (std::size_t k = 0; k < nf; ++k) {
      if (all || u01(rng) < 0.3F) p.features[i * nf + k] = std::nanf("");
    }
  }
}

// A side x side problem with nf features: each label a mixture of 3 components, except
// `single` with one Gaussian, and the label offsets `bias`.
Problem mixture_problem(std::mt19937& rng, int side, int nf, Terrain single, const std::array<float, kNumTerrain>& bias) {
  Problem p = random_problem(rng, side, side, nf);
  add_mixtures(rng, p, 3);
  p.model.components[static_cast<std::size_t>(single)] = 0;
  p.model.bias = bias;
  return p;
}

// E_f of a mixture label is -log sum_c w_c prod_k N(f_k; mu_ck, sigma_ck) + bias, computed
// here from the density itself; the plain energy and the samplers' coefficients agree with it,
// and a label without a mixture keeps eq. 4.4 exactly.
TEST(MrfEnergy, MixtureFeatureEnergyIsMinusLogOfTheDensity) {
  std::mt19937 rng(5);
  const Problem p = mixture_problem(rng, 4, 3, Terrain::Street, {0.0F, 0.25F, -0.5F, 1.0F});
  ASSERT_EQ(validate(p, 16), ProblemStatus::Ok);
  expect_energies_are_the_density(p);
  // A broken mixture is refused.
  Problem bad = p;
  bad.model.mixture[2][0].weight *= 2.0F;  // weights no longer sum to 1
  EXPECT_EQ(validate(bad, 16), ProblemStatus::BadModel);
  bad = p;
  bad.model.mixture[3][1].stddev[0] = 0.0F;
  EXPECT_EQ(validate(bad, 16), ProblemStatus::BadModel);
  bad = p;
  bad.model.components[2] = kMaxComponents + 1;
  EXPECT_EQ(validate(bad, 16), ProblemStatus::BadModel);
}

// A feature a cell does not measure (NaN) is marginalised out: E_f is -log of the density of
// the measured features alone, for single Gaussians and mixtures, and a cell measuring
// nothing has E_f = bias for every label. An infinite feature is still refused.
TEST(MrfEnergy, UnmeasuredFeaturesAreMarginalisedOut) {
  std::mt19937 rng(23);
  Problem p = mixture_problem(rng, 8, 4, Terrain::Rough, {0.0F, 0.5F, -0.25F, 0.75F});
  drop_features(rng, p);
  ASSERT_EQ(validate(p, 64), ProblemStatus::Ok);
  expect_energies_are_the_density(p);
  int partial = 0;
  for (std::size_t cell = 0; cell < 64; ++cell) {
    if (p.state[cell] != CellState::Data) continue;
    const float* f = p.features.data() + cell * 4;
    const int missing = std::isnan(f[0]) + std::isnan(f[1]) + std::isnan(f[2]) + std::isnan(f[3]);
    partial += missing > 0 && missing < 4 ? 1 : 0;
    if (missing < 4) continue;
    for (const Terrain t : kSampledLabels) {
      EXPECT_NEAR(feature_energy(p, static_cast<int>(cell), t), p.model.bias[static_cast<std::size_t>(t)], 1e-6);  // float weights
    }
  }
  EXPECT_GT(partial, 5);
  // With unmeasured rates, whether a feature is measured adds -log(rate) or -log(1 - rate).
  std::uniform_real_distribution<float> u01(0.0F, 1.0F);
  for (const Terrain t : kSampledLabels) {
    for (int k = 0; k < 4; ++k) {
      p.model.unmeasured[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] = k == 2 ? 0.0F : 0.9F * u01(rng);
    }
  }
  ASSERT_EQ(validate(p, 64), ProblemStatus::Ok);
  expect_energies_are_the_density(p);
  Problem bad_rate = p;
  bad_rate.model.unmeasured[2][1] = 1.0F;
  EXPECT_EQ(validate(bad_rate, 64), ProblemStatus::BadModel);
  // Not the same as any value in the feature's place: dropping a feature changes E_f.
  Problem full = random_problem(rng, 1, 1, 2);
  full.state[0] = CellState::Data;
  Problem half = full;
  half.features[1] = std::nanf("");
  EXPECT_NE(feature_energy(full, 0, Terrain::Street), feature_energy(half, 0, Terrain::Street));
  half.features[1] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(validate(half, 1), ProblemStatus::BadFeatureValue);
}

// With mixtures, too, every variant conditions on the same energies; also with unmeasured
// features.
TEST(MrfEnergy, AllVariantsHaveTheSameConditionalEnergiesWithMixtures) {
  std::mt19937 rng(17);
  const auto samplers = all_variants();
  for (const auto& [w, h, nf, nc] : {std::tuple{3, 3, 2, 2}, {17, 9, 3, 4}, {64, 64, 8, kMaxComponents}, {20, 7, kMaxFeatures, 3}}) {
    Problem p = random_problem(rng, w, h, nf);
    add_mixtures(rng, p, nc);
    expect_same_conditionals(samplers, p, random_labels(rng, p));
    drop_features(rng, p);
    expect_same_conditionals(samplers, p, random_labels(rng, p));
    for (const Terrain t : kSampledLabels) p.model.unmeasured[static_cast<std::size_t>(t)].fill(0.2F + 0.1F * static_cast<float>(t));
    expect_same_conditionals(samplers, p, random_labels(rng, p));
  }
}

// Far from every component of every label (each component's energy above the 745 at which
// exp(-E) is 0 in double), the plain energy of a mixture stays finite and every variant still
// conditions on it: a density summed as it stands would be 0 and its -log +inf.
TEST(MrfEnergy, MixtureEnergyFarFromEveryComponentStaysFinite) {
  std::mt19937 rng(23);
  const auto samplers = all_variants();
  Problem p = random_problem(rng, 9, 7, 3);
  add_mixtures(rng, p, 4);
  for (std::size_t i = 0; i < p.features.size(); ++i) p.features[i] = 200.0F + static_cast<float>(i % 5);
  for (int cell = 0; cell < p.width * p.height; ++cell) {
    if (p.state[static_cast<std::size_t>(cell)] != CellState::Data) continue;
    for (const Terrain t : kSampledLabels) {
      const double e = feature_energy(p, cell, t);
      ASSERT_TRUE(std::isfinite(e)) << cell;
      ASSERT_GT(e, 745.0) << cell;
    }
  }
  expect_same_conditionals(samplers, p, random_labels(rng, p));
}

TEST(MrfEnergy, BadInputIsReportedAndLabelsUntouched) {
  std::mt19937 rng(3);
  const Problem good = random_problem(rng, 6, 5, 2);
  BasicSampler basic;
  ProductionSampler production;
  const auto expect_status = [&](const Problem& p, std::size_t labels_size, ProblemStatus want) {
    for (Sampler* s : {static_cast<Sampler*>(&basic), static_cast<Sampler*>(&production)}) {
      std::vector<Terrain> labels(labels_size, Terrain::Obstacle);
      const SampleStats st = s->run(p, labels, Schedule{}, 1);
      EXPECT_EQ(st.status, want) << s->name() << ": " << to_string(st.status);
      if (want != ProblemStatus::Ok) {
        EXPECT_EQ(labels, std::vector<Terrain>(labels_size, Terrain::Obstacle)) << s->name();
      }
    }
  };
  expect_status(good, 30, ProblemStatus::Ok);
  expect_status(good, 29, ProblemStatus::BadLabelsSize);
  Problem p = good;
  p.features[3] = std::nanf("");  // not measured: valid
  p.state[1] = CellState::Data;
  expect_status(p, 30, ProblemStatus::Ok);
  p.features[3] = -std::numeric_limits<float>::infinity();
  expect_status(p, 30, ProblemStatus::BadFeatureValue);
  p = good;
  p.model.stddev[2][1] = 0.0F;
  expect_status(p, 30, ProblemStatus::BadModel);
  p = good;
  p.features.pop_back();
  expect_status(p, 30, ProblemStatus::BadFeatureSize);
  p = good;
  p.state[4] = static_cast<CellState>(7);
  expect_status(p, 30, ProblemStatus::BadCellState);
  p = good;
  p.width = 0;
  expect_status(p, 0, ProblemStatus::BadDimensions);
  p = good;
  p.beta = std::nanf("");
  expect_status(p, 30, ProblemStatus::BadWeights);
  SamplerConfig small;
  small.max_width = 4;
  small.max_height = 4;
  ProductionSampler tiny(small);
  std::vector<Terrain> labels(30, Terrain::Obstacle);
  EXPECT_EQ(tiny.run(good, labels, Schedule{}, 1).status, ProblemStatus::TooLarge);
  Schedule bad;
  bad.t_end = 0.0F;
  EXPECT_EQ(basic.run(good, labels, bad, 1).status, ProblemStatus::BadSchedule);
}

}  // namespace
}  // namespace terraind::mrf
