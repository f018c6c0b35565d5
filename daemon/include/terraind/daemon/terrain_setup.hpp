// Wiring of the terrain classifier from the configuration (grid:, features:, mrf:, lidar.mount).
#pragma once

#include "terraind/config/config.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::setup {

/// The classifier's plain configuration from the validated configuration.
terrain::ClassifierConfig classifier_config(const config::Config& c);

/// The feature set of features.set (for training); throws config::ConfigError on an
/// unknown name.
terrain::Model feature_set(const config::Config& c);

}  // namespace terraind::setup
