// libFuzzer target for the YAML readers (config/): any input is read as a daemon configuration
// (its first line, when the input starts with '+', as a --set override of the rest), as a
// model file and as a label map. Each either loads or throws ConfigError, whose message names
// the file; nothing else may escape (a yaml-cpp conversion error, std::out_of_range, ...).
// A model the reader accepts must also be one the classifier accepts (or refuses with
// std::invalid_argument) and must come back from model_to_yaml exactly as it was read.
// Seeded with the shipped configurations, models and label maps. Built by
// tests/fuzz/CMakeLists.txt under -DTERRAIND_FUZZ=ON.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/config/label_map.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "fuzz_util.hpp"

namespace cfg = terraind::config;
namespace tt = terraind::terrain;

using terraind::fuzz::check;

namespace {

bool named(const cfg::ConfigError& e, const char* origin) {
  return std::strstr(e.what(), origin) != nullptr || std::strstr(e.what(), "--set") != nullptr;
}

// Same bits, or both NaN.
bool same(float a, float b) { return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0; }

void check_model(const tt::Model& m, const cfg::ModelInfo& info) {
  // what the reader accepted, the classifier takes or refuses with a reason
  tt::ClassifierConfig c;
  c.geometry = terraind::GridGeometry::from_size(5.0, 0.5);
  c.threads = 1;
  try {
    tt::TerrainClassifier classifier(c, m);
  } catch (const std::invalid_argument&) {
  }
  // and writes back to the same model
  const tt::Model back = cfg::load_model_string(cfg::model_to_yaml(m, info), "round-trip.yaml");
  check(back.num_features == m.num_features);
  check(same(back.intensity_scan_mean, m.intensity_scan_mean));
  for (int k = 0; k < m.num_features; ++k) check(back.features[static_cast<std::size_t>(k)] == m.features[static_cast<std::size_t>(k)]);
  for (std::size_t l = 0; l < back.gaussians.mean.size(); ++l) {
    check(back.gaussians.components[l] == m.gaussians.components[l]);
    for (int k = 0; k < m.num_features; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      check(same(back.gaussians.mean[l][ku], m.gaussians.mean[l][ku]));
      check(same(back.gaussians.stddev[l][ku], m.gaussians.stddev[l][ku]));
      check(same(back.gaussians.unmeasured[l][ku], m.gaussians.unmeasured[l][ku]));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  std::string yaml = text;
  if (!text.empty() && text[0] == '+') {
    const auto nl = text.find('\n');
    overrides.push_back(text.substr(1, nl == std::string::npos ? std::string::npos : nl - 1));
    yaml = nl == std::string::npos ? std::string() : text.substr(nl + 1);
  }
  try {
    (void)cfg::load_string(yaml, "fuzz.yaml", "fuzz-dir", overrides);
  } catch (const cfg::ConfigError& e) {
    check(named(e, "fuzz.yaml"));
  }
  try {
    cfg::ModelInfo info;
    const tt::Model m = cfg::load_model_string(text, "fuzz-model.yaml", &info);
    check_model(m, info);
  } catch (const cfg::ConfigError& e) {
    check(named(e, "fuzz-model.yaml"));
  }
  try {
    (void)cfg::load_label_map_string(text, "fuzz-labels.yaml");
  } catch (const cfg::ConfigError& e) {
    check(named(e, "fuzz-labels.yaml"));
  }
  return 0;
}
