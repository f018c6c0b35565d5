// The trained feature model file (config/models/*.yaml): per-label Gaussians per feature
// (thesis 4.3.4, eq. 4.4). Validated like the configuration: errors name the key and line.
//
//   features: [roughness, height_difference]
//   labels:
//     street:   {mean: [-3.9, -2.6], stddev: [0.5, 0.6], cells: 12000}
//     rough:    {mean: [...], stddev: [...], cells: ...}
//     obstacle: {mean: [...], stddev: [...], cells: ...}
//   intensity_scan_mean: 0.29   # models with an intensity feature: the training scans' mean
//   training: {scans: 40, label_map: semantickitti, min_purity: 0.0}   # informational
//
// A label may add `mixture:`, a list of 2-8 {weight, mean, stddev} whose weights sum to 1
// (mrf::FeatureModel::components): its feature term is then -log of the mixture's density,
// and mean/stddev are the label's overall moments.
#pragma once

#include <filesystem>
#include <string>

#include "terraind/pipeline/terrain/features.hpp"

namespace terraind::config {

/// What a model was trained on (written for the record; not needed to classify).
struct ModelInfo {
  long scans = 0;
  std::string label_map;
  double min_purity = 0.0;
  std::array<long, 4> cells{};  ///< training cells per label (index by Terrain code)
};

/// Reads and validates a model file; throws ConfigError naming the file, line and key.
terrain::Model load_model_file(const std::filesystem::path& file, ModelInfo* info = nullptr);
terrain::Model load_model_string(const std::string& yaml, const std::string& origin,
                                 ModelInfo* info = nullptr);
/// YAML text of a model (round-trips through load_model_string exactly: 9 significant digits).
std::string model_to_yaml(const terrain::Model& model, const ModelInfo& info);
/// Writes model_to_yaml to FILE; throws ConfigError when it cannot.
void save_model_file(const std::filesystem::path& file, const terrain::Model& model,
                     const ModelInfo& info);

}  // namespace terraind::config
