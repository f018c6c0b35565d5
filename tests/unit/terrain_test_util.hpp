// Hand-built scans for the terrain classifier tests: points and one-feature models.
#pragma once

#include <initializer_list>
#include <vector>

#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::test {

/// Appends a point (sensor frame, metres).
inline void add_point(std::vector<Point>& pts, double x, double y, double z, float intensity = 0.3F) {
  Point p;
  p.x_m = static_cast<float>(x);
  p.y_m = static_cast<float>(y);
  p.z_m = static_cast<float>(z);
  p.intensity = intensity;
  pts.push_back(p);
}

/// A model over one feature: one Gaussian per label, means and standard deviations given
/// for Street, Rough and Obstacle in the feature's own (log) space.
inline terrain::Model one_feature_model(terrain::Feature f, float street, float street_sd, float rough,
                                        float rough_sd, float obstacle, float obstacle_sd) {
  terrain::Model m;
  m.num_features = 1;
  m.features = {f};
  m.gaussians.num_features = 1;
  m.gaussians.mean[1] = {street};
  m.gaussians.stddev[1] = {street_sd};
  m.gaussians.mean[2] = {rough};
  m.gaussians.stddev[2] = {rough_sd};
  m.gaussians.mean[3] = {obstacle};
  m.gaussians.stddev[3] = {obstacle_sd};
  return m;
}

/// A model for feature extraction only (compute_features): the given features, unit widths.
inline terrain::Model extraction_model(std::initializer_list<terrain::Feature> features) {
  terrain::Model m;
  m.num_features = 0;
  for (const terrain::Feature f : features) m.features[static_cast<std::size_t>(m.num_features++)] = f;
  m.gaussians.num_features = m.num_features;
  for (auto& row : m.gaussians.stddev) row.fill(1.0F);
  return m;
}

}  // namespace terraind::test
