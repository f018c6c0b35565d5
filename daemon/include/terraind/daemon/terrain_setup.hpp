// Wiring of the terrain classifier from the configuration (grid:, features:, mrf:, lidar.mount).
#pragma once

#include "terraind/config/config.hpp"
#include "terraind/pipeline/egomotion/label_memory.hpp"
#include "terraind/pipeline/egomotion/navigator.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/tracking/objects.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"

namespace terraind::setup {

/// The classifier's plain configuration from the validated configuration.
terrain::ClassifierConfig classifier_config(const config::Config& c);

/// The scan matcher of egomotion.source icp (levelled with lidar.mount roll and pitch, its
/// ground model starting lidar.mount.z_m below the sensor).
egomotion::ScanMatcherConfig scan_matcher_config(const config::Config& c);
egomotion::LabelMemoryConfig label_memory_config(const config::Config& c);
/// The EKF of the egomotion thread (egomotion.ekf, the lidar's mounting on the vehicle).
egomotion::NavigatorConfig navigator_config(const config::Config& c);

/// The moving-object detector and tracker of tracking: (docs/tracking.md).
tracking::ObjectConfig object_config(const config::Config& c);
tracking::TrackerConfig tracker_config(const config::Config& c);

/// The feature set of features.set (for training); throws config::ConfigError on an
/// unknown name.
terrain::Model feature_set(const config::Config& c);

}  // namespace terraind::setup
