// The learned features (cell_mlp.hpp, docs/terrain.md "Learned features"): the perceptron's
// arithmetic on a hand-made network, training that learns what per-label diagonal Gaussians
// cannot (a label that depends on two features jointly), repeatably for a seed; the model
// file keeps the network exactly and refuses an incomplete one; the classifier computes the
// learned features of every cell with data.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "terrain_test_util.hpp"
#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/pipeline/mrf/random.hpp"
#include "terraind/pipeline/terrain/cell_mlp.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace tt = terraind::terrain;
using tt::Feature;

namespace {

std::vector<float> cell(float height_difference, float intensity) {
  std::vector<float> f(tt::kNumFeatureKinds, 0.0F);
  f[static_cast<int>(Feature::HeightDifference)] = height_difference;
  f[static_cast<int>(Feature::Intensity)] = intensity;
  return f;
}

tt::CellMlp hand_made() {
  tt::CellMlp m;
  m.num_inputs = 2;
  m.hidden = 2;
  m.inputs[0] = Feature::HeightDifference;
  m.inputs[1] = Feature::Intensity;
  m.mean = {1.0F, 0.5F};
  m.sd = {2.0F, 0.25F};
  m.w1 = {1.0F, -1.0F, 0.5F, 2.0F};  // h0 = x0 - x1, h1 = 0.5 x0 + 2 x1
  m.b1 = {0.0F, -1.0F};
  m.w2 = {1.0F, 0.0F, 0.0F, 1.0F, -1.0F, 1.0F};
  m.b2 = {0.1F, 0.2F, 0.3F};
  return m;
}

}  // namespace

TEST(CellMlp, ComputesItsLogitsAndFeaturesByHand) {
  const tt::CellMlp m = hand_made();
  m.validate();
  // x = ((5 - 1) / 2, (1 - 0.5) / 0.25) = (2, 2): h = relu(0, 1 + 4 - 1) = (0, 4)
  float z[3];
  m.logits(cell(5.0F, 1.0F), z);
  EXPECT_FLOAT_EQ(z[0], 0.1F);
  EXPECT_FLOAT_EQ(z[1], 4.2F);
  EXPECT_FLOAT_EQ(z[2], 4.3F);
  float sr = 0.0F, ob = 0.0F;
  m.features(cell(5.0F, 1.0F), sr, ob);
  EXPECT_FLOAT_EQ(sr, 0.1F - 4.2F);
  EXPECT_NEAR(ob, 4.3 - std::log(std::exp(0.1) + std::exp(4.2)), 1e-5);
  // A non-finite input takes its mean: x = (0, 2), h = relu(-2, 3) = (0, 3)
  m.logits(cell(std::nanf(""), 1.0F), z);
  EXPECT_FLOAT_EQ(z[1], 3.2F);
  tt::CellMlp bad = m;
  bad.w1.pop_back();
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = m;
  bad.sd[1] = 0.0F;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = m;
  bad.inputs[0] = Feature::MlpObstacle;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

// Street where both features are low, Obstacle where both are high, Rough where exactly one
// is: per feature the three labels overlap completely (each label's marginals span the same
// ranges), so no diagonal Gaussian per label separates them; the perceptron does.
TEST(CellMlp, LearnsWhatDiagonalGaussiansCannotAndRepeatsForASeed) {
  const std::vector<Feature> inputs = {Feature::HeightDifference, Feature::Intensity};
  auto make = [&](std::uint64_t seed) {
    tt::MlpTrainingConfig c;
    c.seed = seed;
    c.epochs = 20;
    tt::MlpTrainer t(inputs, c, 0.5);
    terraind::mrf::SplitMix64 rng(99);
    for (int i = 0; i < 4000; ++i) {
      const float a = static_cast<float>(rng.uniform()), b = static_cast<float>(rng.uniform());
      const int label = (a > 0.5F) == (b > 0.5F) ? (a > 0.5F ? 3 : 1) : 2;
      t.add(cell(a, b), label);
    }
    return t.finish();
  };
  const tt::CellMlp m = make(1);
  int right = 0, total = 0;
  terraind::mrf::SplitMix64 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const float a = static_cast<float>(rng.uniform()), b = static_cast<float>(rng.uniform());
    if (std::abs(a - 0.5F) < 0.05F || std::abs(b - 0.5F) < 0.05F) continue;  // the boundaries
    const int label = (a > 0.5F) == (b > 0.5F) ? (a > 0.5F ? 3 : 1) : 2;
    float z[3];
    m.logits(cell(a, b), z);
    const int got = z[0] >= z[1] && z[0] >= z[2] ? 1 : (z[1] >= z[2] ? 2 : 3);
    right += got == label ? 1 : 0;
    ++total;
  }
  EXPECT_GT(static_cast<double>(right) / total, 0.95) << right << " of " << total;
  EXPECT_EQ(make(1).w1, m.w1);  // the same seed: the same network
  EXPECT_NE(make(2).w1, m.w1);
  tt::MlpTrainer few(inputs, {}, 0.5);
  few.add(cell(0.1F, 0.1F), 1);
  EXPECT_THROW((void)few.finish(), std::runtime_error);
}

TEST(CellMlp, ModelFileKeepsTheNetworkAndRefusesAnIncompleteOne) {
  tt::Model model = terraind::test::one_feature_model(Feature::MlpObstacle, -3.0F, 1.0F, -1.0F, 1.0F, 2.0F, 1.0F);
  model.mlp = hand_made();
  const std::string y = terraind::config::model_to_yaml(model, {});
  const tt::Model back = terraind::config::load_model_string(y, "model.yaml");
  EXPECT_EQ(back.mlp.num_inputs, 2);
  EXPECT_EQ(back.mlp.hidden, 2);
  EXPECT_EQ(back.mlp.inputs[1], Feature::Intensity);
  EXPECT_EQ(back.mlp.w1, model.mlp.w1);
  EXPECT_EQ(back.mlp.b2, model.mlp.b2);
  EXPECT_EQ(back.mlp.sd, model.mlp.sd);
  auto message = [](const std::string& text) {
    try {
      (void)terraind::config::load_model_string(text, "model.yaml");
    } catch (const terraind::config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  const std::string no_net = y.substr(0, y.find("perceptron:")) + y.substr(y.find("training:"));
  EXPECT_NE(message(no_net).find("need a perceptron"), std::string::npos) << message(no_net);
  std::string short_w1 = y;
  short_w1.replace(short_w1.find("w1: [1, "), 8, "w1: [");
  EXPECT_NE(message(short_w1).find("perceptron.w1"), std::string::npos) << message(short_w1);
  EXPECT_NE(message(short_w1).find("expected 4 numbers"), std::string::npos);
}

// The classifier fills the learned features of every cell with data from its other features.
TEST(CellMlp, ClassifierComputesTheLearnedFeaturesOfEveryCell) {
  std::vector<terraind::Point> pts;
  for (int i = 0; i < 400; ++i) {
    terraind::test::add_point(pts, 3.0 + 0.05 * (i % 20), -1.0 + 0.1 * (i / 20), -1.7 + 0.01 * (i % 7), 0.2F + 0.001F * static_cast<float>(i % 50));
  }
  tt::Model model = terraind::test::one_feature_model(Feature::MlpObstacle, -3.0F, 1.0F, -1.0F, 1.0F, 2.0F, 1.0F);
  model.mlp = hand_made();
  tt::ClassifierConfig cfg;
  cfg.geometry = terraind::GridGeometry::from_size(20.0, 0.5);
  cfg.threads = 1;
  tt::TerrainClassifier c(cfg, model);
  std::vector<std::uint8_t> out(pts.size());
  c.classify(pts, out);
  int checked = 0;
  for (int i = 0; i < cfg.geometry.num_cells(); ++i) {
    if (!c.has_features(i)) continue;
    const auto f = c.all_features(i);
    float sr = 0.0F, ob = 0.0F;
    model.mlp.features(f, sr, ob);
    EXPECT_FLOAT_EQ(f[static_cast<int>(Feature::MlpStreetRough)], sr);
    EXPECT_FLOAT_EQ(f[static_cast<int>(Feature::MlpObstacle)], ob);
    const auto cu = static_cast<std::size_t>(i);
    EXPECT_FLOAT_EQ(c.problem().features[cu], ob);  // the model's one feature
    ++checked;
  }
  EXPECT_GE(checked, 8);  // the points span 1 m x 2 m: 2 x 4 cells
  tt::Model no_net = model;
  no_net.mlp = {};
  EXPECT_THROW(tt::TerrainClassifier(cfg, no_net), std::invalid_argument);
}
