#include "terraind/pipeline/terrain/labels.hpp"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace terraind::terrain {

Trainer::Trainer(const Model& features, double min_purity, int components)
    : model_(features), min_purity_(min_purity), components_(components) {
  if (components < 1 || components > mrf::kMaxComponents) {
    throw std::invalid_argument("mixture components must be 1.." + std::to_string(mrf::kMaxComponents));
  }
}

std::array<mrf::MixtureComponent, mrf::kMaxComponents> fit_mixture(std::span<const float> samples,
                                                                   int num_features, int components,
                                                                   float min_stddev, int iterations,
                                                                   int restarts) {
  const auto nf = static_cast<std::size_t>(num_features);
  const std::size_t n = samples.size() / nf;
  const auto nc = static_cast<std::size_t>(components);
  if (components < 1 || components > mrf::kMaxComponents || num_features < 1 ||
      num_features > mrf::kMaxFeatures) {
    throw std::invalid_argument("fit_mixture: components or features out of range");
  }
  if (n < 2 * nc) throw std::invalid_argument("fit_mixture: fewer samples than twice the components");
  auto x = [&](std::size_t i, std::size_t k) { return samples[i * nf + k]; };
  // Scale per feature, so that the k-means++ distances weigh the features alike.
  std::array<double, mrf::kMaxFeatures> mean{}, var{};
  std::array<double, mrf::kMaxFeatures> count{};
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < nf; ++k) {
      const float v = x(i, k);
      if (std::isnan(v)) continue;
      count[k] += 1.0;
      mean[k] += v;
      var[k] += static_cast<double>(v) * v;
    }
  }
  std::array<double, mrf::kMaxFeatures> scale{};
  for (std::size_t k = 0; k < nf; ++k) {
    if (count[k] < 2.0) throw std::invalid_argument("fit_mixture: a feature measured in fewer than 2 samples");
    mean[k] /= count[k];
    var[k] = std::max(var[k] / count[k] - mean[k] * mean[k], static_cast<double>(min_stddev) * min_stddev);
    scale[k] = 1.0 / std::sqrt(var[k]);
  }
  auto dist2 = [&](std::size_t i, const std::array<float, mrf::kMaxFeatures>& c) {
    double d = 0.0;
    for (std::size_t k = 0; k < nf; ++k) {
      const float v = x(i, k);
      if (!std::isnan(v)) d += (v - c[k]) * (v - c[k]) * scale[k] * scale[k];
    }
    return d;
  };
  std::array<mrf::MixtureComponent, mrf::kMaxComponents> best_fit{};
  double best_loglik = -std::numeric_limits<double>::infinity();
  std::vector<double> d2(n);
  std::vector<double> resp(n * nc);
  constexpr double kRegularisation = 0.01;
  for (int restart = 0; restart < restarts; ++restart) {
    const std::uint64_t stream = 0x6d69787475726555ULL + 16 * static_cast<std::uint64_t>(restart);
    auto uniform = [stream](std::uint64_t i) {
      return static_cast<double>(mrf::mix64(stream + i) >> 11) * 0x1.0p-53;
    };
    // k-means++ start: the first centre is a hashed pick, each next one drawn by squared distance.
    std::array<mrf::MixtureComponent, mrf::kMaxComponents> out{};
    auto set_centre = [&](std::size_t c, std::size_t i) {
      for (std::size_t k = 0; k < nf; ++k) {
        const float v = x(i, k);
        out[c].mean[k] = std::isnan(v) ? static_cast<float>(mean[k]) : v;
        out[c].stddev[k] = static_cast<float>(std::sqrt(var[k]));
      }
      out[c].weight = 1.0F / static_cast<float>(nc);
    };
    set_centre(0, static_cast<std::size_t>(uniform(0) * static_cast<double>(n)) % n);
    std::fill(d2.begin(), d2.end(), std::numeric_limits<double>::infinity());
    for (std::size_t c = 1; c < nc; ++c) {
      double total = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        d2[i] = std::min(d2[i], dist2(i, out[c - 1].mean));
        total += d2[i];
      }
      double u = uniform(c) * total;
      std::size_t pick = n - 1;
      for (std::size_t i = 0; i < n; ++i) {
        u -= d2[i];
        if (u <= 0.0) {
          pick = i;
          break;
        }
      }
      set_centre(c, pick);
    }
    // EM. Missing features drop out of a sample's likelihood and of that feature's moments.
    double previous = -std::numeric_limits<double>::infinity();
    for (int it = 0; it < iterations; ++it) {
      const double before = previous;
      double loglik = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        std::array<double, mrf::kMaxComponents> e{};
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t c = 0; c < nc; ++c) {
          double ec = -std::log(static_cast<double>(out[c].weight));
          for (std::size_t k = 0; k < nf; ++k) {
            const float v = x(i, k);
            if (std::isnan(v)) continue;
            const double s = out[c].stddev[k];
            const double d = (v - out[c].mean[k]) / s;
            ec += 0.5 * d * d + std::log(s);
          }
          e[c] = ec;
          best = std::min(best, ec);
        }
        double* r = resp.data() + i * nc;
        double sum = 0.0;
        for (std::size_t c = 0; c < nc; ++c) sum += r[c] = std::exp(best - e[c]);
        for (std::size_t c = 0; c < nc; ++c) r[c] /= sum;
        loglik += -best + std::log(sum);
      }
      for (std::size_t c = 0; c < nc; ++c) {
        double w = 0.0;
        std::array<double, mrf::kMaxFeatures> rs{}, s1{}, s2{};
        for (std::size_t i = 0; i < n; ++i) {
          const double r = resp[i * nc + c];
          w += r;
          for (std::size_t k = 0; k < nf; ++k) {
            const float v = x(i, k);
            if (std::isnan(v)) continue;
            rs[k] += r;
            s1[k] += r * v;
            s2[k] += r * v * v;
          }
        }
        out[c].weight = static_cast<float>(std::max(w / static_cast<double>(n), 1e-6));
        // Variances regularised by (kRegularisation * the feature's overall stddev)^2, so that a
        // component on a clamped value (many cells at a feature's floor) keeps a finite width.
        for (std::size_t k = 0; k < nf; ++k) {
          if (rs[k] < 1e-9) continue;  // keeps the previous mean and width
          const double m = s1[k] / rs[k];
          const double v = std::max(0.0, s2[k] / rs[k] - m * m) + kRegularisation * kRegularisation * var[k];
          out[c].mean[k] = static_cast<float>(m);
          out[c].stddev[k] = std::max(min_stddev, static_cast<float>(std::sqrt(v)));
        }
      }
      float wsum = 0.0F;
      for (std::size_t c = 0; c < nc; ++c) wsum += out[c].weight;
      for (std::size_t c = 0; c < nc; ++c) out[c].weight /= wsum;
      previous = loglik;
      if (loglik - before < 1e-7 * std::abs(loglik)) break;
    }
    if (previous > best_loglik) {
      best_loglik = previous;
      best_fit = out;
    }
  }
  return best_fit;
}

void Trainer::add_scan(const TerrainClassifier& classifier, std::span<const std::uint16_t> classes,
                       const LabelMap& map) {
  const auto cells = static_cast<std::size_t>(classifier.grid().geometry.num_cells());
  const ScanStats& st = classifier.stats();
  if (st.in_grid > 0 && std::isfinite(st.mean_intensity)) {
    intensity_sum_ += static_cast<double>(st.mean_intensity) * static_cast<double>(st.in_grid);
    intensity_points_ += static_cast<double>(st.in_grid);
  }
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
      const bool measured = classifier.feature_measured(static_cast<int>(c), model_.features[ku]);
      if (classifier.has_scan_lines() || !TerrainClassifier::is_scanline_feature(model_.features[ku])) {
        ++eligible_[b][ku];
      }
      const float value = measured ? f[static_cast<std::size_t>(model_.features[ku])]
                                   : std::numeric_limits<float>::quiet_NaN();
      if (components_ > 1) samples_[b].push_back(value);  // NaN: left out of the mixture's terms
      if (!measured) continue;
      ++n_[b][ku];
      const double x = value;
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
        throw std::runtime_error(std::string(terrain_name(static_cast<Terrain>(l))) + " has " + std::to_string(n_[lu][ku]) +
                                 " training cells for feature " + std::string(feature_name(m.features[ku])) +
                                 "; need at least 2 (the label map gives it no cell, or the scans show too few)");
      }
      const double nn = static_cast<double>(n_[lu][ku]);
      const double mean = sum_[lu][ku] / nn;
      const double var = std::max(0.0, sum2_[lu][ku] / nn - mean * mean);
      m.gaussians.mean[lu][ku] = static_cast<float>(mean);
      m.gaussians.stddev[lu][ku] = std::max(min_stddev, static_cast<float>(std::sqrt(var)));
      // The share of the label's cells without the feature, of those that could have it; kept
      // below 1 (a label never measuring a feature has already been refused above).
      const double missing = 1.0 - nn / static_cast<double>(eligible_[lu][ku]);  // measured ones are eligible
      m.gaussians.unmeasured[lu][ku] = static_cast<float>(std::clamp(missing, 0.0, 0.999));
    }
  }
  if (components_ > 1) {
    for (Terrain l : mrf::kSampledLabels) {
      const auto lu = static_cast<std::size_t>(l);
      if (samples_[lu].size() / static_cast<std::size_t>(m.num_features) < static_cast<std::size_t>(2 * components_)) {
        throw std::runtime_error(std::string(terrain_name(l)) + " has " +
                                 std::to_string(samples_[lu].size() / static_cast<std::size_t>(m.num_features)) +
                                 " training cells; features.train_components " + std::to_string(components_) +
                                 " needs at least " + std::to_string(2 * components_));
      }
    }
    // The three labels' fits are independent: one thread each (the HDL-64E model's take 40 s
    // one after the other on a 2-core x86 machine, 22 s so). The same arithmetic either way,
    // so the same model to the last bit.
    std::array<std::future<std::array<mrf::MixtureComponent, mrf::kMaxComponents>>, kNumTerrain> fits;
    for (Terrain l : mrf::kSampledLabels) {
      const auto lu = static_cast<std::size_t>(l);
      fits[lu] = std::async(std::launch::async, [this, lu, nf = m.num_features, min_stddev] {
        return fit_mixture(samples_[lu], nf, components_, std::max(min_stddev, 1e-3F));
      });
    }
    for (Terrain l : mrf::kSampledLabels) {
      const auto lu = static_cast<std::size_t>(l);
      m.gaussians.components[lu] = components_;
      m.gaussians.mixture[lu] = fits[lu].get();
    }
  }
  const bool uses_intensity = std::any_of(m.features.begin(), m.features.begin() + m.num_features,
                                          [](Feature f) { return TerrainClassifier::is_intensity_feature(f); });
  if (uses_intensity && intensity_points_ > 0.0) {
    m.intensity_scan_mean = static_cast<float>(intensity_sum_ / intensity_points_);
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
