#include "terraind/pipeline/terrain/labels.hpp"

#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace terraind::terrain {

Trainer::Trainer(const Model& features, double min_purity) : model_(features), min_purity_(min_purity) {}

void Trainer::add_scan(const TerrainClassifier& classifier, std::span<const std::uint16_t> classes,
                       const LabelMap& map) {
  const auto cells = static_cast<std::size_t>(classifier.grid().geometry.num_cells());
  votes_.assign(cells, {0, 0, 0, 0});
  const auto pc = classifier.point_cells();
  const std::size_t n = std::min(pc.size(), classes.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (pc[i] < 0) continue;
    const int t = map.of(classes[i]);
    if (t <= 0) continue;
    ++votes_[static_cast<std::size_t>(pc[i])][static_cast<std::size_t>(t)];
  }
  for (std::size_t c = 0; c < cells; ++c) {
    if (!classifier.has_features(static_cast<int>(c))) continue;
    const auto& v = votes_[c];
    const int total = v[1] + v[2] + v[3];
    if (total == 0) continue;
    int best = 1;
    for (int l = 2; l <= 3; ++l) {
      if (v[static_cast<std::size_t>(l)] > v[static_cast<std::size_t>(best)]) best = l;
    }
    if (static_cast<double>(v[static_cast<std::size_t>(best)]) < min_purity_ * total) continue;
    const auto b = static_cast<std::size_t>(best);
    const auto f = classifier.all_features(static_cast<int>(c));
    ++cells_[b];
    for (int k = 0; k < model_.num_features; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      if (!classifier.feature_measured(static_cast<int>(c), model_.features[ku])) continue;
      ++n_[b][ku];
      const double x = f[static_cast<std::size_t>(model_.features[ku])];
      sum_[b][ku] += x;
      sum2_[b][ku] += x * x;
    }
  }
}

Model Trainer::finish(float min_stddev) const {
  Model m = model_;
  m.gaussians.num_features = m.num_features;
  for (int l = 1; l < kNumTerrain; ++l) {
    const auto lu = static_cast<std::size_t>(l);
    for (int k = 0; k < m.num_features; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      if (n_[lu][ku] < 2) {
        throw std::runtime_error("label " + std::to_string(l) + " has " + std::to_string(n_[lu][ku]) +
                                 " training cells for feature " + std::string(feature_name(m.features[ku])) +
                                 "; need at least 2");
      }
      const double nn = static_cast<double>(n_[lu][ku]);
      const double mean = sum_[lu][ku] / nn;
      const double var = std::max(0.0, sum2_[lu][ku] / nn - mean * mean);
      m.gaussians.mean[lu][ku] = static_cast<float>(mean);
      m.gaussians.stddev[lu][ku] = std::max(min_stddev, static_cast<float>(std::sqrt(var)));
    }
  }
  return m;
}

void RuntimeStats::add(double v) {
  if (n == 0) {
    min = max = v;
  } else {
    min = std::min(min, v);
    max = std::max(max, v);
  }
  ++n;
  sum += v;
  sum2 += v * v;
}

double RuntimeStats::stddev() const {
  if (n < 2) return 0.0;
  const double m = mean();
  return std::sqrt(std::max(0.0, (sum2 - static_cast<double>(n) * m * m) / static_cast<double>(n - 1)));
}

void Evaluator::add_frame(std::span<const Point> points, std::span<const std::uint16_t> classes,
                          std::span<const std::uint8_t> point_labels, const LabelGrid& grid,
                          const LabelMap& map) {
  if (classes.size() != points.size() || point_labels.size() != points.size()) {
    throw std::invalid_argument("points, labels and per-point output differ in length");
  }
  ++frames;
  const int n = grid.geometry.cells;
  // Same float32 arithmetic as the scorer (numpy float32 points against the YAML's values).
  const auto res = static_cast<float>(grid.geometry.cell_m);
  const auto org = static_cast<float>(grid.geometry.origin_m());
  struct Cell {
    std::array<int, kNumTerrain> votes{};
    int pred = 0;
  };
  std::unordered_map<std::int64_t, Cell> cells;
  cells.reserve(20000);
  struct PointRef {
    std::int64_t key;
    int truth;
  };
  std::vector<PointRef> region;
  region.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point& p = points[i];
    const bool valid = std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m) > 0.0F;
    if (!valid) continue;
    const int t = map.of(classes[i]);
    if (std::abs(p.x_m) <= kPointHalfM && std::abs(p.y_m) <= kPointHalfM && t != LabelMap::kIgnored &&
        !map.pointwise_ignored[classes[i]]) {
      const bool gt_ground = t == 1 || t == 2;
      const bool pr_ground = point_labels[i] == 1 || point_labels[i] == 2;
      if (gt_ground && pr_ground) ++ground_pointwise.tp;
      else if (!gt_ground && pr_ground) ++ground_pointwise.fp;
      else if (gt_ground && !pr_ground) ++ground_pointwise.fn;
      else ++ground_pointwise.tn;
    }
    if (std::abs(p.x_m) > kCellHalfM || std::abs(p.y_m) > kCellHalfM || t == LabelMap::kIgnored) continue;
    const auto col = static_cast<std::int64_t>(std::floor((p.x_m - org) / res));
    const auto rowy = static_cast<std::int64_t>(std::floor((p.y_m - org) / res));
    int pred = 0;
    if (col >= 0 && col < n && rowy >= 0 && rowy < n) {
      pred = static_cast<int>(grid.at(static_cast<int>(col), static_cast<int>(rowy)));
    }
    const std::int64_t key = (rowy + 100000) * 1000000 + (col + 100000);
    Cell& c = cells[key];
    ++c.votes[static_cast<std::size_t>(t)];
    c.pred = pred;
    region.push_back({key, t});
  }
  std::unordered_map<std::int64_t, int> truth;
  truth.reserve(cells.size());
  for (const auto& [key, c] : cells) {
    int maj = 1;
    for (int l = 2; l <= 3; ++l) {
      if (c.votes[static_cast<std::size_t>(l)] > c.votes[static_cast<std::size_t>(maj)]) maj = l;
    }
    truth[key] = maj;
    const int p = c.pred;
    ++cells_scored;
    std::array<bool, kNumTerrain> counted{};
    if (p == 3 && c.votes[3] > 0) {
      ++cellwise[3].tp;
      counted[3] = true;
      ++cells_agree;
    } else if (p == maj) {
      ++cellwise[static_cast<std::size_t>(p)].tp;
      counted[static_cast<std::size_t>(p)] = true;
      ++cells_agree;
    } else {
      if (p >= 1) {
        ++cellwise[static_cast<std::size_t>(p)].fp;
        counted[static_cast<std::size_t>(p)] = true;
      }
      ++cellwise[static_cast<std::size_t>(maj)].fn;
      counted[static_cast<std::size_t>(maj)] = true;
    }
    for (int l = 1; l <= 3; ++l) {
      if (!counted[static_cast<std::size_t>(l)]) ++cellwise[static_cast<std::size_t>(l)].tn;
    }
  }
  // thesis point-wise: each labelled point of the square against its cell's label
  for (const auto& r : region) {
    const Cell& c = cells[r.key];
    const int p = c.pred;
    const int g = r.truth;
    if (p == 3 && c.votes[3] > 0) {
      if (g == 3) ++pointwise[3].tp;  // non-Obstacle points here count for nothing
    } else if (p == g) {
      ++pointwise[static_cast<std::size_t>(g)].tp;
    } else {
      if (p >= 1) ++pointwise[static_cast<std::size_t>(p)].fp;
      ++pointwise[static_cast<std::size_t>(g)].fn;
    }
  }
}

}  // namespace terraind::terrain
