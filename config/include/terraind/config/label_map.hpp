// Label map files (config/labels/*.yaml): raw dataset class id -> terrain label or ignored.
//
//   name: semantickitti
//   street: [40, 44, 48, 49, 60]
//   rough: [72]
//   obstacle: [10, 11, ...]
//   ignore: [0, 1]                 # unlabeled, outlier: not scored, not trained
//   default: obstacle              # ids not listed (street | rough | obstacle | ignore)
//   pointwise_ignore: [70]         # left out of the point-wise ground-vs-obstacle score
#pragma once

#include <filesystem>
#include <string>

#include "terraind/pipeline/terrain/labels.hpp"

namespace terraind::config {

/// Reads and validates a label map; throws ConfigError naming the file, line and key (an id
/// listed under two labels is an error).
terrain::LabelMap load_label_map(const std::filesystem::path& file);
terrain::LabelMap load_label_map_string(const std::string& yaml, const std::string& origin);

}  // namespace terraind::config
