// A small learned per-cell feature: a one-hidden-layer perceptron over some of a cell's
// measured features, trained on labelled cells to give the log-odds of the labels. Its two
// outputs enter the MRF as features like any other, each with its per-label Gaussians or
// mixture (eq. 4.4), so the energy keeps the thesis' form; what the perceptron adds is a
// non-linear combination of the features that the diagonal Gaussians cannot express
// (docs/terrain.md, "Learned features").
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/terrain/feature_kind.hpp"

namespace terraind::terrain {

inline constexpr int kMaxMlpInputs = 16;
inline constexpr int kMaxMlpHidden = 128;

/// inputs -> (x - mean) / sd -> ReLU(W1 x + b1) -> W2 h + b2 = 3 logits (Street, Rough,
/// Obstacle). An input that is not finite takes its mean (0 after scaling).
struct CellMlp {
  int num_inputs = 0;   ///< 0: no perceptron
  int hidden = 0;
  std::array<Feature, kMaxMlpInputs> inputs{};
  std::vector<float> mean, sd;  ///< num_inputs
  std::vector<float> w1, b1;    ///< hidden x num_inputs (row-major), hidden
  std::vector<float> w2, b2;    ///< 3 x hidden, 3

  [[nodiscard]] bool empty() const { return num_inputs == 0; }
  /// Logits of Street, Rough, Obstacle from a cell's features (indexed by Feature).
  void logits(std::span<const float> all_features, float out[3]) const;
  /// The two learned features: log p(Street) / p(Rough) and log p(Obstacle) / p(Street or Rough).
  void features(std::span<const float> all_features, float& street_rough, float& obstacle) const;
  /// Throws std::invalid_argument naming what is inconsistent (sizes, counts, non-finite values).
  void validate() const;
};

struct MlpTrainingConfig {
  int hidden = 32;
  int epochs = 15;
  int batch = 256;
  float learning_rate = 2e-3F;
  std::uint64_t seed = 1;
};

/// Collects labelled cells (the Trainer's rule: a cell's label is the majority of its labelled
/// points, kept when that majority reaches min_purity) and fits the perceptron by Adam on the
/// cross-entropy. Deterministic for a given seed and input order.
class MlpTrainer {
 public:
  MlpTrainer(std::span<const Feature> inputs, const MlpTrainingConfig& config, double min_purity);
  /// One labelled cell: its features (indexed by Feature) and its label (1-3).
  void add(std::span<const float> all_features, int label);
  [[nodiscard]] std::size_t size() const { return labels_.size(); }
  /// Throws std::runtime_error with fewer than 10 cells of any label.
  [[nodiscard]] CellMlp finish() const;
  [[nodiscard]] double min_purity() const { return min_purity_; }

 private:
  std::vector<Feature> inputs_;
  MlpTrainingConfig config_;
  double min_purity_;
  std::vector<float> x_;     ///< size() x inputs
  std::vector<int> labels_;  ///< 1-3
};

}  // namespace terraind::terrain
