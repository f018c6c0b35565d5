// The learned per-cell feature (cell_mlp.hpp).
#include "terraind/pipeline/terrain/cell_mlp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "terraind/pipeline/mrf/random.hpp"

namespace terraind::terrain {

namespace {

float scaled_input(const CellMlp& m, std::span<const float> f, int k) {
  const auto ku = static_cast<std::size_t>(k);
  const float x = f[static_cast<std::size_t>(m.inputs[ku])];
  return std::isfinite(x) ? (x - m.mean[ku]) / m.sd[ku] : 0.0F;
}

float log_sum_exp2(float a, float b) {
  const float hi = std::max(a, b);
  return hi + std::log1p(std::exp(std::min(a, b) - hi));
}

}  // namespace

void CellMlp::logits(std::span<const float> all_features, float out[3]) const {
  float x[kMaxMlpInputs];
  for (int k = 0; k < num_inputs; ++k) x[k] = scaled_input(*this, all_features, k);
  float h[kMaxMlpHidden];
  for (int j = 0; j < hidden; ++j) {
    const float* w = w1.data() + static_cast<std::ptrdiff_t>(j) * num_inputs;
    float a = b1[static_cast<std::size_t>(j)];
    for (int k = 0; k < num_inputs; ++k) a += w[k] * x[k];
    h[j] = a > 0.0F ? a : 0.0F;
  }
  for (int l = 0; l < 3; ++l) {
    const float* w = w2.data() + static_cast<std::ptrdiff_t>(l) * hidden;
    float a = b2[static_cast<std::size_t>(l)];
    for (int j = 0; j < hidden; ++j) a += w[j] * h[j];
    out[l] = a;
  }
}

void CellMlp::features(std::span<const float> all_features, float& street_rough, float& obstacle) const {
  float z[3];
  logits(all_features, z);
  street_rough = z[0] - z[1];
  obstacle = z[2] - log_sum_exp2(z[0], z[1]);
}

void CellMlp::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("perceptron: " + what); };
  if (num_inputs < 1 || num_inputs > kMaxMlpInputs) fail("1-" + std::to_string(kMaxMlpInputs) + " inputs expected");
  if (hidden < 1 || hidden > kMaxMlpHidden) fail("1-" + std::to_string(kMaxMlpHidden) + " hidden units expected");
  const auto d = static_cast<std::size_t>(num_inputs), h = static_cast<std::size_t>(hidden);
  if (mean.size() != d || sd.size() != d) fail("mean and sd need one value per input");
  if (w1.size() != h * d || b1.size() != h) fail("w1 needs hidden x inputs values, b1 hidden");
  if (w2.size() != 3 * h || b2.size() != 3) fail("w2 needs 3 x hidden values, b2 3");
  for (int k = 0; k < num_inputs; ++k) {
    if (static_cast<int>(inputs[static_cast<std::size_t>(k)]) >= kNumFeatureKinds) fail("an input is not a feature");
    if (is_learned_feature(inputs[static_cast<std::size_t>(k)])) fail("an input is itself a learned feature");
  }
  for (const auto* v : {&mean, &sd, &w1, &b1, &w2, &b2}) {
    for (const float x : *v) {
      if (!std::isfinite(x)) fail("a value is not finite");
    }
  }
  for (const float s : sd) {
    if (!(s > 0.0F)) fail("an input's sd is not > 0");
  }
}

MlpTrainer::MlpTrainer(std::span<const Feature> inputs, const MlpTrainingConfig& config, double min_purity)
    : inputs_(inputs.begin(), inputs.end()), config_(config), min_purity_(min_purity) {
  if (inputs_.empty() || inputs_.size() > static_cast<std::size_t>(kMaxMlpInputs)) {
    throw std::invalid_argument("perceptron: 1-" + std::to_string(kMaxMlpInputs) + " inputs expected");
  }
  for (const Feature f : inputs_) {
    if (is_learned_feature(f)) throw std::invalid_argument("perceptron: an input is itself a learned feature");
  }
  if (config.hidden < 1 || config.hidden > kMaxMlpHidden || config.epochs < 1 || config.batch < 1 ||
      !(config.learning_rate > 0.0F)) {
    throw std::invalid_argument("perceptron: hidden 1-" + std::to_string(kMaxMlpHidden) +
                                ", epochs, batch and learning rate > 0 expected");
  }
}

void MlpTrainer::add(std::span<const float> all_features, int label) {
  for (const Feature f : inputs_) x_.push_back(all_features[static_cast<std::size_t>(f)]);
  labels_.push_back(label);
}

CellMlp MlpTrainer::finish() const {
  const std::size_t n = labels_.size();
  const std::size_t d = inputs_.size();
  const auto h = static_cast<std::size_t>(config_.hidden);
  std::array<std::size_t, 4> per_label{};
  for (const int l : labels_) ++per_label[static_cast<std::size_t>(l)];
  for (int l = 1; l <= 3; ++l) {
    if (per_label[static_cast<std::size_t>(l)] < 10) {
      throw std::runtime_error("perceptron: label " + std::to_string(l) + " has " +
                               std::to_string(per_label[static_cast<std::size_t>(l)]) +
                               " training cells; need at least 10");
    }
  }
  CellMlp m;
  m.num_inputs = static_cast<int>(d);
  m.hidden = config_.hidden;
  std::copy(inputs_.begin(), inputs_.end(), m.inputs.begin());
  // Input scaling from the finite values.
  m.mean.assign(d, 0.0F);
  m.sd.assign(d, 1.0F);
  for (std::size_t k = 0; k < d; ++k) {
    double s = 0.0, s2 = 0.0;
    long c = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const float v = x_[i * d + k];
      if (!std::isfinite(v)) continue;
      s += v;
      s2 += static_cast<double>(v) * v;
      ++c;
    }
    if (c > 0) {
      const double mu = s / static_cast<double>(c);
      m.mean[k] = static_cast<float>(mu);
      m.sd[k] = static_cast<float>(std::max(1e-6, std::sqrt(std::max(0.0, s2 / static_cast<double>(c) - mu * mu))));
    }
  }
  std::vector<float> x(n * d);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < d; ++k) {
      const float v = x_[i * d + k];
      x[i * d + k] = std::isfinite(v) ? (v - m.mean[k]) / m.sd[k] : 0.0F;
    }
  }
  // He initialisation from a fixed stream (Box-Muller on SplitMix64 uniforms).
  mrf::SplitMix64 rng(config_.seed ^ 0x6d6c70ULL);
  auto normal = [&rng]() {
    const double u1 = std::max(1e-12, rng.uniform()), u2 = rng.uniform();
    return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
  };
  m.w1.resize(h * d);
  m.b1.assign(h, 0.0F);
  m.w2.resize(3 * h);
  m.b2.assign(3, 0.0F);
  for (float& w : m.w1) w = normal() * std::sqrt(2.0F / static_cast<float>(d));
  for (float& w : m.w2) w = normal() * std::sqrt(2.0F / static_cast<float>(h));
  // Adam on the mean cross-entropy of each mini-batch.
  std::vector<float*> params = {m.w1.data(), m.b1.data(), m.w2.data(), m.b2.data()};
  const std::array<std::size_t, 4> sizes = {h * d, h, 3 * h, 3};
  std::array<std::vector<float>, 4> grad, mom, var;
  for (std::size_t p = 0; p < 4; ++p) {
    grad[p].assign(sizes[p], 0.0F);
    mom[p].assign(sizes[p], 0.0F);
    var[p].assign(sizes[p], 0.0F);
  }
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::vector<float> a1(h), z1(h), g1(h);
  const float b1c = 0.9F, b2c = 0.999F, eps = 1e-8F;
  double b1t = 1.0, b2t = 1.0;
  const auto batch = static_cast<std::size_t>(config_.batch);
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    for (std::size_t i = n - 1; i > 0; --i) {  // Fisher-Yates
      const auto j = static_cast<std::size_t>(rng.next() % (i + 1));
      std::swap(order[i], order[j]);
    }
    for (std::size_t start = 0; start < n; start += batch) {
      const std::size_t end = std::min(n, start + batch);
      for (auto& g : grad) std::fill(g.begin(), g.end(), 0.0F);
      const float inv = 1.0F / static_cast<float>(end - start);
      for (std::size_t s = start; s < end; ++s) {
        const std::size_t i = order[s];
        const float* xi = x.data() + i * d;
        for (std::size_t j = 0; j < h; ++j) {
          float a = m.b1[j];
          for (std::size_t k = 0; k < d; ++k) a += m.w1[j * d + k] * xi[k];
          a1[j] = a;
          z1[j] = a > 0.0F ? a : 0.0F;
        }
        float o[3];
        for (std::size_t l = 0; l < 3; ++l) {
          float a = m.b2[l];
          for (std::size_t j = 0; j < h; ++j) a += m.w2[l * h + j] * z1[j];
          o[l] = a;
        }
        const float mx = std::max({o[0], o[1], o[2]});
        float p[3], sum = 0.0F;
        for (int l = 0; l < 3; ++l) sum += (p[l] = std::exp(o[l] - mx));
        const auto y = static_cast<std::size_t>(labels_[i] - 1);
        float go[3];
        for (std::size_t l = 0; l < 3; ++l) go[l] = (p[l] / sum - (l == y ? 1.0F : 0.0F)) * inv;
        std::fill(g1.begin(), g1.end(), 0.0F);
        for (std::size_t l = 0; l < 3; ++l) {
          grad[3][l] += go[l];
          for (std::size_t j = 0; j < h; ++j) {
            grad[2][l * h + j] += go[l] * z1[j];
            g1[j] += go[l] * m.w2[l * h + j];
          }
        }
        for (std::size_t j = 0; j < h; ++j) {
          if (a1[j] <= 0.0F) continue;
          grad[1][j] += g1[j];
          for (std::size_t k = 0; k < d; ++k) grad[0][j * d + k] += g1[j] * xi[k];
        }
      }
      b1t *= b1c;
      b2t *= b2c;
      const auto c1 = static_cast<float>(1.0 - b1t), c2 = static_cast<float>(1.0 - b2t);
      for (std::size_t q = 0; q < 4; ++q) {
        for (std::size_t k = 0; k < sizes[q]; ++k) {
          const float g = grad[q][k];
          mom[q][k] = b1c * mom[q][k] + (1.0F - b1c) * g;
          var[q][k] = b2c * var[q][k] + (1.0F - b2c) * g * g;
          params[q][k] -= config_.learning_rate * (mom[q][k] / c1) / (std::sqrt(var[q][k] / c2) + eps);
        }
      }
    }
  }
  m.validate();
  return m;
}

}  // namespace terraind::terrain
