// grid:, features:, mrf:, model: sections (owned by the terrain classification area).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace terraind::config {

struct GridConfig {
  double size_m = 60.0;     ///< side of the square grid, 20..100 m (thesis 4.3.1)
  double cell_m = 0.51282;  ///< cell side (thesis: 51.282 cm)
};

struct FeaturesConfig {
  int min_points = 1;       ///< a cell with fewer points has no features
  /// Cells with fewer points get the model's least informative roughness and height
  /// difference (docs/terrain.md).
  int shape_min_points = 3;
  std::string unmeasured = "neutral";  ///< neutral | marginal (docs/terrain.md, "Features")
  /// Local ground of a cell: its lowest point within this radius (m).
  double ground_radius_m = 3.0;
  /// Ground seeds: cells whose lowest point is within this of the local ground (m).
  double ground_seed_m = 0.1;
  /// The ground grows to neighbouring cells whose lowest point differs by at most this (m).
  double ground_step_m = 0.2;
  /// ... and whose lowest point lies at most this above the growth path's lower cone of
  /// slope ground_rise_slope (m; 0 disables).
  double ground_rise_m = 0.0;
  double ground_rise_slope = 0.1;
  /// Per-point output: points of an Obstacle cell less than this above the cell's ground are
  /// ground points (they take the ground label of the area).
  double point_ground_m = 0.2;
  /// ... or above the cell's fitted plane, in sloped cells whose points deviate from their
  /// plane by less than this on average (m; 0 disables).
  double plane_ground_m = 0.03;
  /// ... and only in Obstacle cells with at least this many Street / Rough neighbours of 8
  /// (0: always).
  int point_ground_neighbours = 0;
  /// Per-point output: points of a Street or Rough cell more than this above the cell's
  /// ground are obstacle points (a trunk or bush in a cell the grid calls ground; 0 disables).
  double point_obstacle_m = 0.0;
  /// Grid: a cell whose highest point lies more than this above the cell's ground is Obstacle
  /// whatever its features say (0 disables).
  double cell_obstacle_m = 0.0;
  int cell_obstacle_min_points = 1;  ///< points that high a cell needs for the rule
  /// Grid: a Street / Rough cell next to an Obstacle cell whose highest point lies more than
  /// this above its ground is Obstacle (0 disables).
  double edge_obstacle_m = 0.0;
  /// Grid: an Obstacle cell the ground surface reached whose highest point lies less than
  /// this above its ground (flat, at ground level: the neighbourhood term spread Obstacle into
  /// it) is ground (0 disables).
  double flat_ground_m = 0.0;
  /// Input intensities are multiplied by this before the features see them (the model's
  /// units: 0-1 in KITTI's files, 0-255 from the Velodyne decoder).
  double intensity_scale = 1.0;
  /// rescale | drop | keep: a scan outside the model's intensity range is rescaled to the
  /// model's training mean intensity (rescale), classified without the model's intensity
  /// features (drop) or with them as they are (keep).
  std::string intensity_mismatch = "rescale";
  /// rescale: the factor is the model's training mean over the mean intensity of the last this
  /// many rescaled scans (1: each scan's own mean; docs/terrain.md, "Intensity in other units").
  int intensity_rescale_scans = 100;
  /// Features `terraind train` learns, in order (names of docs/terrain.md). A model file
  /// names its own features; classification uses the model's list.
  std::vector<std::string> set = {"roughness", "height_difference"};
  /// Training leaves out cells whose majority label holds less than this share of points.
  double train_min_purity = 0.0;
  /// Gaussians per label `terraind train` fits (1: the single Gaussian of eq. 4.4; 2-4: a
  /// mixture, FeatureModel::components).
  int train_components = 1;
  std::size_t max_points = 1U << 19;  ///< points per scan the classifier's buffers hold
};

struct MrfConfig {
  double alpha = 0.4;             ///< eq. 4.5
  double beta = 0.8;              ///< eq. 4.3 (4-neighbours; diagonals weighted by distance)
  /// Offsets added to the feature energy of Street, Rough, Obstacle (a label prior).
  std::vector<double> label_bias = {0.0, 0.0, 0.0};
  std::string sampler = "production";  ///< basic | feature | multicore | production
  int sweeps = 20;
  double t_start = 1.0;
  double cooling = 0.85;
  double t_end = 0.05;
  double stop_change_fraction = 0.0;
  double fill_radius_m = 2.0;     ///< no-data cells farther than this from data stay Unknown
  double blind_radius_m = 0.0;    ///< no-data cells nearer than this to the sensor stay Unknown
  int threads = 2;                ///< sampler worker threads (multicore / production)
  /// production: grids of fewer cells run on the calling thread alone (0: always all threads)
  int pool_min_cells = 4096;
  /// production: 0, or the first 2K scans alternate between one thread and the pool and the
  /// path with the lower 90th percentile of MRF time is kept (docs/mrf.md)
  int pool_choose_scans = 0;
  std::uint64_t seed = 1;
  int runs = 1;                   ///< annealing runs per scan whose per-cell majority is kept
  bool warm_start = true;         ///< start from the previous scan's labels
};

struct ModelConfig {
  std::filesystem::path path;     ///< trained feature model (config/models/*.yaml)
};

}  // namespace terraind::config
