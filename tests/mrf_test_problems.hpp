// MRF problems for the sampler tests and benchmarks: small hand-made ones and one built from a
// real KITTI HDL-64E scan (binned here with simple features until the grid/feature stage is
// used instead).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/terrain/features.hpp"

namespace terraind::test {

/// A plausible two-feature model (roughness m, height difference m) in the spirit of the
/// thesis: streets flat and smooth, rough ground bumpier, obstacles tall.
inline mrf::FeatureModel thesis_like_model() {
  mrf::FeatureModel m;
  m.num_features = 2;
  const auto set = [&m](Terrain t, float r_mu, float r_sd, float h_mu, float h_sd) {
    const auto l = static_cast<std::size_t>(t);
    m.mean[l][0] = r_mu;
    m.stddev[l][0] = r_sd;
    m.mean[l][1] = h_mu;
    m.stddev[l][1] = h_sd;
  };
  set(Terrain::Street, 0.015F, 0.015F, 0.06F, 0.05F);
  set(Terrain::Rough, 0.05F, 0.04F, 0.20F, 0.15F);
  set(Terrain::Obstacle, 0.25F, 0.25F, 1.50F, 1.20F);
  return m;
}

struct ScanGridOptions {
  double size_m = 100.0;
  double cell_m = 0.51282;
  int min_points = 3;
  double fill_radius_m = 2.0;
};

/// Reads a KITTI .bin scan (float32 x, y, z, intensity, little-endian).
inline std::vector<Point> read_scan_points(const std::filesystem::path& bin) {
  std::ifstream in(bin, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open scan " + bin.string());
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() % 16 != 0) throw std::runtime_error("scan size not a multiple of 16: " + bin.string());
  std::vector<Point> points(bytes.size() / 16);
  for (std::size_t i = 0; i < points.size(); ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, sizeof v);
    points[i].x_m = v[0];
    points[i].y_m = v[1];
    points[i].z_m = v[2];
    points[i].intensity = v[3];
  }
  return points;
}

/// The MRF problem the terrain classifier (pipeline/terrain) builds from a real scan: its
/// levelled grid, its features (roughness and height difference, log-scaled as in
/// docs/terrain.md) and fill radius, with a hand-set model in that feature space (the
/// thesis_like_model() values through the same log transforms).
inline mrf::Problem pipeline_scan_problem(const std::filesystem::path& bin, double size_m) {
  const std::vector<Point> points = read_scan_points(bin);
  terrain::Model model;
  model.num_features = 2;
  model.features[0] = terrain::Feature::Roughness;
  model.features[1] = terrain::Feature::HeightDifference;
  const auto set = [&model](Terrain t, float r_mu, float r_sd, float h_mu, float h_sd) {
    const auto l = static_cast<std::size_t>(t);
    model.gaussians.mean[l][0] = std::log(0.005F + r_mu);
    model.gaussians.stddev[l][0] = r_sd;
    model.gaussians.mean[l][1] = std::log(0.02F + h_mu);
    model.gaussians.stddev[l][1] = h_sd;
  };
  set(Terrain::Street, 0.015F, 0.5F, 0.06F, 0.5F);
  set(Terrain::Rough, 0.05F, 0.6F, 0.20F, 0.6F);
  set(Terrain::Obstacle, 0.25F, 1.0F, 1.50F, 1.0F);
  terrain::ClassifierConfig config;
  config.geometry = GridGeometry::from_size(size_m, config.geometry.cell_m);
  config.schedule.sweeps = 0;  // only the problem is wanted here
  config.max_points = std::max<std::size_t>(config.max_points, points.size());
  terrain::TerrainClassifier classifier(config, model);
  std::vector<std::uint8_t> point_labels(points.size());
  classifier.classify(points, point_labels);
  return classifier.problem();
}

/// Reads a KITTI .bin scan (float32 x, y, z, intensity) and builds an MRF problem on the
/// sensor-centred grid: height difference (max - min z) and roughness (mean absolute deviation
/// of z from the cell mean) per cell with at least min_points points (Data); cells without
/// enough points within fill_radius_m of a Data cell are NoData, the rest Fixed.
inline mrf::Problem scan_problem(const std::filesystem::path& bin, const ScanGridOptions& o = {}) {
  std::ifstream in(bin, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open scan " + bin.string());
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() % 16 != 0) throw std::runtime_error("scan size not a multiple of 16: " + bin.string());
  const std::size_t n = bytes.size() / 16;
  const GridGeometry g = GridGeometry::from_size(o.size_m, o.cell_m);
  const auto cells = static_cast<std::size_t>(g.num_cells());
  std::vector<std::vector<float>> z(cells);
  for (std::size_t i = 0; i < n; ++i) {
    float p[4];
    std::memcpy(p, bytes.data() + 16 * i, sizeof p);  // little-endian float32 on every target here
    int ix = 0;
    int iy = 0;
    if (g.cell_of(p[0], p[1], ix, iy)) z[static_cast<std::size_t>(iy * g.cells + ix)].push_back(p[2]);
  }
  mrf::Problem pr;
  pr.width = g.cells;
  pr.height = g.cells;
  pr.model = thesis_like_model();
  pr.state.assign(cells, mrf::CellState::Fixed);
  pr.features.assign(cells * 2, 0.0F);
  std::vector<char> data(cells, 0);
  for (std::size_t c = 0; c < cells; ++c) {
    const auto& v = z[c];
    if (static_cast<int>(v.size()) < o.min_points) continue;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    double mean = 0.0;
    for (const float h : v) mean += h;
    mean /= static_cast<double>(v.size());
    double mad = 0.0;
    for (const float h : v) mad += std::abs(h - mean);
    mad /= static_cast<double>(v.size());
    pr.features[2 * c] = static_cast<float>(mad);
    pr.features[2 * c + 1] = *hi - *lo;
    data[c] = 1;
  }
  const int r = static_cast<int>(o.fill_radius_m / o.cell_m);
  for (int iy = 0; iy < g.cells; ++iy) {
    for (int ix = 0; ix < g.cells; ++ix) {
      const auto c = static_cast<std::size_t>(iy * g.cells + ix);
      if (data[c] != 0) {
        pr.state[c] = mrf::CellState::Data;
        continue;
      }
      bool near = false;
      for (int dy = -r; dy <= r && !near; ++dy) {
        for (int dx = -r; dx <= r && !near; ++dx) {
          const int jx = ix + dx;
          const int jy = iy + dy;
          if (dx * dx + dy * dy > r * r || jx < 0 || jy < 0 || jx >= g.cells || jy >= g.cells) continue;
          near = data[static_cast<std::size_t>(jy * g.cells + jx)] != 0;
        }
      }
      if (near) pr.state[c] = mrf::CellState::NoData;
    }
  }
  return pr;
}

}  // namespace terraind::test
