// Per-cell terrain features (thesis 4.3.2) and the trained feature model (4.3.3-4.3.4).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

#include "terraind/pipeline/mrf/problem.hpp"

namespace terraind::terrain {

/// The laser-based features a cell can have. The model file names the ones it uses, in
/// order; camera features (thesis 4.3.2 H, FH, C) would join this list.
enum class Feature : std::uint8_t {
  /// Local height disturbance [NDPP09]: the mean absolute deviation (m) of the cell's point
  /// heights from the least-squares plane through them (slopes ridge-regularised, so a cell
  /// crossed by a single scan ring still gets a plane). Used as log(0.005 m + value).
  Roughness = 0,
  /// Highest minus lowest point of the cell (m), thesis 4.3.2 after [HOJ06]. log(0.02 m + value).
  HeightDifference = 1,
  /// Height of the cell's lowest point above the cell's ground elevation (m; the ground
  /// surface grown from the lowest points, TerrainClassifier docs). Large for cells seen only
  /// at tree-crown or wall height. log(0.05 m + value).
  GroundHeight = 2,
  /// Mean lidar intensity of the cell's points, in the sensor's own units (asphalt and grass
  /// reflect differently).
  Intensity = 3,
  /// Height of the cell's highest point above the local ground (m). log(0.05 m + value).
  TopHeight = 4,
  /// Height of the cell's lowest point above the lowest point within ground_radius_m (m):
  /// the local relief (verges and fields lie above the road, ditches below).
  /// log(0.05 m + value).
  LocalRelief = 5,
  /// Mean intensity of all points of the 5x5 cells around the cell (2.5 m): the surface
  /// material of the area, steadier than one cell's few returns.
  AreaIntensity = 6,
  /// Standard deviation of the lowest points of the 5x5 cells around the cell (m): how
  /// uneven the area's surface is (fields undulate, roads do not). log(0.01 m + value).
  AreaRelief = 7,
  /// Height disturbance along the scan lines (m): the mean over the cell's points of
  /// |z_i - (z_prev + z_next) / 2|, prev / next the same laser's neighbouring returns (the
  /// point order's ring stride, found per scan, or the points' laser indices). Grass and
  /// gravel ripple along a ring, asphalt and paving do not; unlike the plane fit it does not
  /// mix rings, so the lasers' small elevation offsets do not swamp it. Measured where the cell holds at least 2 such points.
  /// log(0.0005 m + value).
  ScanlineRoughness = 8,
  /// The same over the 5x5 cells around the cell (measured from 3 points). log(0.0005 m + value).
  AreaScanline = 9,
  /// Highest point of the 3x3 cells around the cell above the cell's ground elevation (m): a
  /// canopy, a hedge or a wall next to the cell (the floor under trees and beside hedges is
  /// labelled with them). log(0.05 m + value).
  AreaTop = 10,
  /// Steepness of the surface across the rings: the mean over the cell's points of the
  /// elevation angle of the step to the same-azimuth return of the next laser up (found from
  /// the point order, like the scan lines), as a pseudo-angle: dz / (|dr| + |dz|), dr the
  /// step in horizontal range, continued past vertical to 2 for steps that come back
  /// towards the sensor. About 0 on level ground, which the upper ring meets further out; 1
  /// on a wall; between them on vegetation, whose returns stack up. Steps longer than 3 m
  /// are not used. Measured where the cell holds at least one such step. Unitless, [-2, 2].
  RingSlope = 11,
};
inline constexpr int kNumFeatureKinds = 12;

std::string_view feature_name(Feature f);
std::optional<Feature> feature_from_name(std::string_view name);

/// A trained model: which features, in which order, and their per-label Gaussians
/// (gaussians.mean/stddev[label][k] belongs to features[k]).
struct Model {
  int num_features = 2;
  std::array<Feature, mrf::kMaxFeatures> features{Feature::Roughness, Feature::HeightDifference};
  mrf::FeatureModel gaussians;
  /// Mean intensity of the training scans' binned points, in the model's units (NaN: not
  /// known, or no intensity feature): what a scan in other units is rescaled to
  /// (ClassifierConfig::intensity_mismatch, Rescale).
  float intensity_scan_mean = std::numeric_limits<float>::quiet_NaN();
};

}  // namespace terraind::terrain
