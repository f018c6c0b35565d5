// grid:, features:, mrf:, model: sections (owned by the terrain classification area).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace terraind::config {

struct GridConfig {
  double size_m = 60.0;     ///< side of the square grid, 20..100 m (thesis 4.3.1)
  double cell_m = 0.51282;  ///< cell side (thesis: 51.282 cm)
};

struct FeaturesConfig {
  int min_points = 3;       ///< a cell with fewer points has no features
};

struct MrfConfig {
  double alpha = 0.4;             ///< eq. 4.5
  double beta = 0.8;              ///< eq. 4.3 (4-neighbours; diagonals weighted by distance)
  std::string sampler = "production";  ///< basic | feature | multicore | production
  int sweeps = 20;
  double t_start = 1.0;
  double cooling = 0.85;
  double t_end = 0.05;
  double stop_change_fraction = 0.0;
  double fill_radius_m = 2.0;     ///< no-data cells farther than this from data stay Unknown
  int threads = 2;                ///< sampler worker threads (multicore / production)
  std::uint64_t seed = 1;
  bool warm_start = true;         ///< start from the previous scan's labels
};

struct ModelConfig {
  std::filesystem::path path;     ///< trained feature model (config/models/*.yaml)
};

}  // namespace terraind::config
