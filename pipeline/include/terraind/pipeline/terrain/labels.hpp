// Ground-truth label mapping, training (thesis 4.3.3) and evaluation (4.4, 4.6).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/terrain/features.hpp"

namespace terraind::terrain {

/// Raw dataset class id (low 16 bits of a SemanticKITTI-layout label) -> terrain label.
struct LabelMap {
  static constexpr std::int8_t kIgnored = -1;
  std::string name;
  /// Terrain code (1-3) or kIgnored, per raw id; ids not listed take the map's default.
  std::vector<std::int8_t> terrain = std::vector<std::int8_t>(65536, kIgnored);
  /// Ids left out of the point-wise ground-vs-obstacle score (vegetation, bush: the
  /// Patchwork++ protocol), besides the ignored ones.
  std::vector<bool> pointwise_ignored = std::vector<bool>(65536, false);

  [[nodiscard]] int of(std::uint16_t id) const { return terrain[id]; }
};

/// Training (thesis 4.3.3): each labelled cell with features contributes its feature vector to
/// the Gaussians of its label. A cell's label is the most frequent terrain label among its
/// labelled points (ties to the lower code: Street, Rough, Obstacle; ignored points do not
/// vote), the same rule the cell-wise evaluation uses for the truth. A cell whose majority
/// label holds less than `min_purity` of its labelled points is left out (mixed cells blur
/// the Gaussians).
class Trainer {
 public:
  /// components > 1: each label's density is also fitted as a mixture of that many diagonal
  /// Gaussians (EM, FeatureModel::components), in addition to its overall mean and stddev.
  Trainer(const Model& features, double min_purity, int components = 1);
  /// After classifier.compute_features(points): adds the scan's cells.
  void add_scan(const TerrainClassifier& classifier, std::span<const std::uint16_t> classes,
                const LabelMap& map);
  /// Mean and standard deviation per label and feature (population stddev, floored at
  /// `min_stddev` so a label seen on very uniform cells does not get a zero width).
  /// Throws std::runtime_error when a label has fewer than 2 training cells for a feature.
  [[nodiscard]] Model finish(float min_stddev = 1e-6F) const;
  [[nodiscard]] long cells(Terrain t) const { return cells_[static_cast<std::size_t>(t)]; }

 private:
  Model model_;
  double min_purity_;
  std::array<long, kNumTerrain> cells_{};
  std::array<std::array<long, mrf::kMaxFeatures>, kNumTerrain> n_{};
  /// Cells that could have measured the feature (all, but for the scan-line features only
  /// those of scans with scan lines): the denominator of FeatureModel::unmeasured.
  std::array<std::array<long, mrf::kMaxFeatures>, kNumTerrain> eligible_{};
  std::array<std::array<double, mrf::kMaxFeatures>, kNumTerrain> sum_{}, sum2_{};
  std::vector<std::array<int, kNumTerrain>> votes_;
  int components_ = 1;
  /// Intensity of the training scans' binned points, summed, and their number
  /// (Model::intensity_scan_mean).
  double intensity_sum_ = 0.0;
  double intensity_points_ = 0.0;
  /// With components_ > 1: every training cell's features per label (num_features floats,
  /// NaN where the cell does not measure the feature).
  std::array<std::vector<float>, kNumTerrain> samples_;
};

/// Fits a mixture of `components` diagonal Gaussians to `samples` (rows of `num_features`
/// floats, NaN = not measured, left out of that feature's terms) by expectation-maximisation
/// from `restarts` deterministic k-means++ starts, keeping the fit of highest likelihood;
/// variances regularised by (0.01 x the feature's overall standard deviation)^2 and standard
/// deviations floored at `min_stddev`.
/// Throws std::invalid_argument when there are fewer rows than twice the components.
std::array<mrf::MixtureComponent, mrf::kMaxComponents> fit_mixture(std::span<const float> samples,
                                                                   int num_features, int components,
                                                                   float min_stddev, int iterations = 200,
                                                                   int restarts = 8);

/// One-label counts. TN (cell-wise) lets TPR/FPR be reported as in Table 4.1.
struct Counts {
  long tp = 0, fp = 0, fn = 0, tn = 0;
  [[nodiscard]] double precision() const { return tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 0.0; }
  [[nodiscard]] double recall() const { return tp + fn > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 0.0; }
  [[nodiscard]] double fpr() const { return fp + tn > 0 ? static_cast<double>(fp) / static_cast<double>(fp + tn) : 0.0; }
  [[nodiscard]] double f1() const {
    const double p = precision(), r = recall();
    return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
  }
};

struct RuntimeStats {
  long n = 0;
  double sum = 0.0, sum2 = 0.0, min = 0.0, max = 0.0;
  void add(double v);
  [[nodiscard]] double mean() const { return n > 0 ? sum / static_cast<double>(n) : 0.0; }
  [[nodiscard]] double stddev() const;
};

/// Evaluation counters (thesis 4.6, and the ground-vs-obstacle measure of ground-segmentation
/// tools), computed exactly as ../shared/tools/score_terrain.py does:
/// - point-wise ground vs obstacle: valid points (not all-zero) with |x|, |y| <= 20 m in the
///   sensor frame, ids not ignored point-wise; ground = Street or Rough truth; predicted
///   ground = per-point output 1 or 2 (Unknown counts as not ground);
/// - cell-wise, over the cells of the 60x60 m square that hold labelled points (points with
///   |x|, |y| <= 30 m, not ignored), a cell the grid does not cover counting as predicted
///   Unknown: truth = majority label (ties to the lower code); a predicted Obstacle cell with
///   any Obstacle point is a TP of Obstacle (the thesis' Obstacle rule); otherwise a match is a
///   TP of that label, a mismatch an FP of the predicted label (none for Unknown) and an FN of
///   the true one; TN per label = scored cells counted neither TP, FP nor FN of that label.
/// - thesis point-wise (4.6): every labelled point of the same square against its cell's
///   label: an Obstacle point in a non-Obstacle cell is an FN of Obstacle (and an FP of the
///   cell's label); a non-Obstacle point in an Obstacle cell that holds an Obstacle point
///   counts for nothing; otherwise a match is a TP, a mismatch an FP of the cell's label and an
///   FN of the point's.
class Evaluator {
 public:
  static constexpr float kPointHalfM = 20.0F;
  static constexpr float kCellHalfM = 30.0F;

  /// `cells` and `origin_m`: the grid exactly as written to PREFIX.yaml.
  void add_frame(std::span<const Point> points, std::span<const std::uint16_t> classes,
                 std::span<const std::uint8_t> point_labels, const LabelGrid& grid,
                 const LabelMap& map);

  Counts ground_pointwise;                   ///< ground (TP) vs obstacle
  std::array<Counts, kNumTerrain> cellwise;  ///< index by Terrain; [0] unused
  std::array<Counts, kNumTerrain> pointwise; ///< thesis point-wise, index by Terrain
  long cells_scored = 0;
  long cells_agree = 0;
  long frames = 0;
};

}  // namespace terraind::terrain
