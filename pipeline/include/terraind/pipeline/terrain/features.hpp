// Per-cell terrain features (thesis 4.3.2) and the trained feature model (4.3.3-4.3.4).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/terrain/cell_mlp.hpp"
#include "terraind/pipeline/terrain/feature_kind.hpp"

namespace terraind::terrain {

/// A trained model: which features, in which order, and their per-label Gaussians
/// (gaussians.mean/stddev[label][k] belongs to features[k]).
struct Model {
  int num_features = 2;
  std::array<Feature, mrf::kMaxFeatures> features{Feature::Roughness, Feature::HeightDifference};
  mrf::FeatureModel gaussians;
  /// The perceptron behind the learned features (MlpStreetRough, MlpObstacle); empty when the
  /// model uses none.
  CellMlp mlp;
};

}  // namespace terraind::terrain
