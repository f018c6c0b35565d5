#include "terraind/config/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "reader.hpp"

namespace terraind::config {

namespace {

YAML::Node parse_yaml(const std::string& yaml, const std::string& origin) {
  YAML::Node root = detail::load_document(yaml, origin);
  if (!root || !root.IsMap()) throw ConfigError(origin + ": a model file must be a YAML mapping");
  return root;
}

std::string read_text(const std::filesystem::path& file, const char* what) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file.string() + ": cannot open " + what);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A list of one number per feature at `key`, each in [lo, hi], into out[0..n). Absent: false,
// or a failure naming the key with `missing` where the key is required.
bool read_per_feature(detail::MapReader& r, const std::string& key, double lo, double hi, std::size_t n,
                      float* out, const char* missing = nullptr) {
  std::vector<double> v;
  if (!r.get(key, v, lo, hi)) {
    if (missing != nullptr) r.fail(key, missing);
    return false;
  }
  if (v.size() != n) r.fail(key, "expected one value per feature (" + std::to_string(n) + ")");
  for (std::size_t k = 0; k < n; ++k) out[k] = static_cast<float>(v[k]);
  return true;
}

// labels.<label>.mixture: a list of {weight, mean, stddev}, 2..kMaxComponents entries whose
// weights sum to 1 (FeatureModel::components).
void read_mixture(detail::MapReader& lr, std::size_t num_features, mrf::FeatureModel& g, std::size_t l) {
  std::vector<detail::MapReader> list = lr.sub_list("mixture");
  const std::size_t n = list.size();
  if (n == 0) return;
  if (n < 2 || n > static_cast<std::size_t>(mrf::kMaxComponents)) {
    lr.fail("mixture", "expected 2 to " + std::to_string(mrf::kMaxComponents) + " components");
  }
  double weights = 0.0;
  for (std::size_t c = 0; c < n; ++c) {
    detail::MapReader& cr = list[c];
    double w = 0.0;
    if (!cr.get("weight", w, 1e-9, 1.0)) cr.fail("weight", "missing (0 < weight <= 1)");
    auto& mc = g.mixture[l][c];
    read_per_feature(cr, "mean", -1e9, 1e9, num_features, mc.mean.data(), "missing");
    read_per_feature(cr, "stddev", 1e-9, 1e9, num_features, mc.stddev.data(), "missing (positive numbers)");
    cr.finish();
    mc.weight = static_cast<float>(w);
    weights += w;
  }
  if (std::abs(weights - 1.0) > 1e-3) lr.fail("mixture", "component weights sum to " + std::to_string(weights) + ", not 1");
  g.components[l] = static_cast<int>(n);
}

void write_floats(std::ostringstream& o, const float* v, int n) {
  char buf[64];
  o << "[";
  for (int k = 0; k < n; ++k) {
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v[k]));
    o << (k > 0 ? ", " : "") << buf;
  }
  o << "]";
}

}  // namespace

terrain::Model load_model_string(const std::string& yaml, const std::string& origin, ModelInfo* info) {
  const detail::Context ctx{origin, {}};
  detail::MapReader r(parse_yaml(yaml, origin), "", ctx);
  terrain::Model m;
  std::vector<std::string> names;
  if (!r.get("features", names)) r.fail("features", "missing (list of feature names)");
  if (names.empty() || names.size() > static_cast<std::size_t>(mrf::kMaxFeatures)) {
    r.fail("features", "expected 1 to " + std::to_string(mrf::kMaxFeatures) + " feature names");
  }
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto f = terrain::feature_from_name(names[k]);
    if (!f) r.fail("features", "unknown feature '" + names[k] + "'");
    for (std::size_t j = 0; j < k; ++j) {
      if (m.features[j] == *f) r.fail("features", "feature '" + names[k] + "' listed twice");
    }
    m.features[k] = *f;
  }
  m.num_features = static_cast<int>(names.size());
  m.gaussians.num_features = m.num_features;
  ModelInfo local;
  {
    detail::MapReader labels = r.sub("labels");
    for (int l = 1; l <= 3; ++l) {
      const std::string key = terraind::terrain_name(static_cast<terraind::Terrain>(l));
      detail::MapReader lr = labels.sub(key);
      const auto lu = static_cast<std::size_t>(l);
      read_per_feature(lr, "mean", -1e9, 1e9, names.size(), m.gaussians.mean[lu].data(), "missing");
      read_per_feature(lr, "stddev", 1e-9, 1e9, names.size(), m.gaussians.stddev[lu].data(),
                       "missing (positive numbers)");
      int cells = 0;
      lr.get("cells", cells, 0, 2000000000);
      local.cells[lu] = cells;
      read_mixture(lr, names.size(), m.gaussians, lu);
      read_per_feature(lr, "unmeasured", 0.0, 0.999999, names.size(), m.gaussians.unmeasured[lu].data());
      lr.finish();
    }
    labels.finish();
  }
  double scan_mean = 0.0;
  if (r.get("intensity_scan_mean", scan_mean, 1e-12, 1e12)) m.intensity_scan_mean = static_cast<float>(scan_mean);
  {
    detail::MapReader t = r.sub("training");
    int scans = 0;
    t.get("scans", scans, 0, 100000000);
    local.scans = scans;
    t.get("label_map", local.label_map);
    t.get("min_purity", local.min_purity, 0.0, 1.0);
    t.finish();
  }
  r.finish();
  if (info != nullptr) *info = local;
  return m;
}

terrain::Model load_model_file(const std::filesystem::path& file, ModelInfo* info) {
  return load_model_string(read_text(file, "model file"), file.string(), info);
}

std::string model_to_yaml(const terrain::Model& model, const ModelInfo& info) {
  std::ostringstream o;
  o << "# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,\n"
       "# thesis eq. 4.4, or a mixture of such Gaussians where a label lists one; unmeasured: the\n"
       "# share of the label's training cells without each feature (features.unmeasured: marginal).\n"
       "# Features are defined in docs/terrain.md (logs of metres where noted).\n";
  o << "features: [";
  for (int k = 0; k < model.num_features; ++k) {
    o << (k > 0 ? ", " : "") << terrain::feature_name(model.features[static_cast<std::size_t>(k)]);
  }
  o << "]\nlabels:\n";
  char buf[64];
  for (int l = 1; l <= 3; ++l) {
    const auto lu = static_cast<std::size_t>(l);
    o << "  " << terraind::terrain_name(static_cast<terraind::Terrain>(l)) << ":\n    mean: ";
    write_floats(o, model.gaussians.mean[lu].data(), model.num_features);
    o << "\n    stddev: ";
    write_floats(o, model.gaussians.stddev[lu].data(), model.num_features);
    o << "\n    cells: " << info.cells[lu] << "\n";
    const auto& missing = model.gaussians.unmeasured[lu];
    if (std::any_of(missing.begin(), missing.begin() + model.num_features, [](float r) { return r > 0.0F; })) {
      o << "    unmeasured: ";
      write_floats(o, missing.data(), model.num_features);
      o << "\n";
    }
    if (model.gaussians.components[lu] > 1) {
      o << "    mixture:\n";
      for (int c = 0; c < model.gaussians.components[lu]; ++c) {
        const auto& mc = model.gaussians.mixture[lu][static_cast<std::size_t>(c)];
        std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(mc.weight));
        o << "      - weight: " << buf << "\n        mean: ";
        write_floats(o, mc.mean.data(), model.num_features);
        o << "\n        stddev: ";
        write_floats(o, mc.stddev.data(), model.num_features);
        o << "\n";
      }
    }
  }
  if (std::isfinite(model.intensity_scan_mean)) {
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(model.intensity_scan_mean));
    o << "# mean intensity of the training scans' points (features.intensity_mismatch: rescale)\n"
      << "intensity_scan_mean: " << buf << "\n";
  }
  o << "training:\n  scans: " << info.scans << "\n";
  if (!info.label_map.empty()) o << "  label_map: " << info.label_map << "\n";
  o << "  min_purity: " << info.min_purity << "\n";
  return o.str();
}

void save_model_file(const std::filesystem::path& file, const terrain::Model& model, const ModelInfo& info) {
  if (file.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
  }
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw ConfigError(file.string() + ": cannot create model file");
  out << model_to_yaml(model, info);
  if (!out) throw ConfigError(file.string() + ": write failed");
}

}  // namespace terraind::config
