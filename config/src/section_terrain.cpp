// grid:, features:, mrf:, model: sections.
#include <algorithm>

#include "reader.hpp"
#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/terrain/features.hpp"

namespace terraind::config::detail {

// lidar.self_filter: all six bounds or none (absent: off); each minimum below its maximum.
void parse_self_filter(MapReader& lidar, SelfFilterConfig& out) {
  MapReader r = lidar.sub("self_filter");
  SelfFilterConfig b;
  static constexpr const char* kKeys[6] = {"x_min_m", "x_max_m", "y_min_m", "y_max_m", "z_min_m", "z_max_m"};
  double* dst[6] = {&b.x_min_m, &b.x_max_m, &b.y_min_m, &b.y_max_m, &b.z_min_m, &b.z_max_m};
  bool present[6] = {};
  int n = 0;
  for (int i = 0; i < 6; ++i) {
    present[i] = r.get(kKeys[i], *dst[i], -50.0, 50.0);
    n += present[i] ? 1 : 0;
  }
  r.finish();
  if (n == 0) {
    out = SelfFilterConfig{};
    return;
  }
  for (int i = 0; i < 6; ++i) {
    if (!present[i]) r.fail(kKeys[i], "missing: self_filter needs all of x_min_m, x_max_m, y_min_m, y_max_m, z_min_m, z_max_m");
  }
  for (int i = 0; i < 6; i += 2) {
    if (!(*dst[i] < *dst[i + 1])) {
      r.fail(kKeys[i], std::string("must be below ") + kKeys[i + 1]);
    }
  }
  b.enabled = true;
  out = b;
}

void parse_terrain(MapReader& root, Config& c) {
  {
    MapReader r = root.sub("grid");
    r.get("size_m", c.grid.size_m, 20.0, 100.0);
    r.get("cell_m", c.grid.cell_m, 0.1, 2.0);
    r.finish();
  }
  {
    MapReader r = root.sub("features");
    auto& f = c.features;
    r.get("min_points", f.min_points, 1, 1000);
    r.get("shape_min_points", f.shape_min_points, 1, 1000);
    r.get_enum("unmeasured", f.unmeasured, {"neutral", "marginal"});
    r.get("ground_radius_m", f.ground_radius_m, 0.0, 20.0);
    r.get("ground_seed_m", f.ground_seed_m, 0.0, 10.0);
    r.get("ground_step_m", f.ground_step_m, 0.0, 10.0);
    r.get("ground_rise_m", f.ground_rise_m, 0.0, 10.0);
    r.get("ground_rise_slope", f.ground_rise_slope, 0.0, 10.0);
    r.get("point_ground_m", f.point_ground_m, 0.0, 10.0);
    r.get("plane_ground_m", f.plane_ground_m, 0.0, 1.0);
    r.get("point_ground_neighbours", f.point_ground_neighbours, 0, 8);
    r.get("point_obstacle_m", f.point_obstacle_m, 0.0, 10.0);
    r.get("cell_obstacle_m", f.cell_obstacle_m, 0.0, 10.0);
    r.get("cell_obstacle_min_points", f.cell_obstacle_min_points, 1, 100000);
    r.get("edge_obstacle_m", f.edge_obstacle_m, 0.0, 10.0);
    r.get("flat_ground_m", f.flat_ground_m, 0.0, 10.0);
    r.get("intensity_scale", f.intensity_scale, 1e-6, 1e6);
    r.get_enum("intensity_mismatch", f.intensity_mismatch, {"drop", "keep", "rescale"});
    r.get("intensity_rescale_scans", f.intensity_rescale_scans, 1, terrain::kMaxRescaleScans);
    if (r.get("set", f.set)) {
      if (f.set.empty() || f.set.size() > static_cast<std::size_t>(mrf::kMaxFeatures)) {
        r.fail("set", "expected 1 to " + std::to_string(mrf::kMaxFeatures) + " feature names");
      }
      for (const auto& name : f.set) {
        if (!terrain::feature_from_name(name)) {
          std::string known;
          for (int k = 0; k < terrain::kNumFeatureKinds; ++k) {
            known += (k > 0 ? ", " : "") + std::string(terrain::feature_name(static_cast<terrain::Feature>(k)));
          }
          r.fail("set", "unknown feature '" + name + "' (expected " + known + ")");
        }
        if (std::count(f.set.begin(), f.set.end(), name) > 1) {
          r.fail("set", "feature '" + name + "' listed twice (a model holds each feature once)");
        }
      }
    }
    r.get("train_min_purity", f.train_min_purity, 0.0, 1.0);
    r.get("train_components", f.train_components, 1, mrf::kMaxComponents);
    int max_points = static_cast<int>(f.max_points);
    r.get("max_points", max_points, 1000, 10000000);
    f.max_points = static_cast<std::size_t>(max_points);
    r.finish();
  }
  {
    MapReader r = root.sub("mrf");
    auto& m = c.mrf;
    r.get("alpha", m.alpha, 0.0, 100.0);
    r.get("beta", m.beta, 0.0, 100.0);
    if (r.get("label_bias", m.label_bias, -100.0, 100.0) && m.label_bias.size() != 3) {
      r.fail("label_bias", "expected 3 numbers: Street, Rough, Obstacle");
    }
    r.get_enum("sampler", m.sampler, {"basic", "feature", "multicore", "production"});
    r.get("sweeps", m.sweeps, 1, 10000);
    r.get("t_start", m.t_start, 1e-6, 1e6);
    r.get("cooling", m.cooling, 1e-3, 1.0);
    r.get("t_end", m.t_end, 1e-6, 1e6);
    r.get("stop_change_fraction", m.stop_change_fraction, 0.0, 1.0);
    r.get("fill_radius_m", m.fill_radius_m, 0.0, 50.0);
    r.get("blind_radius_m", m.blind_radius_m, 0.0, 50.0);
    r.get("threads", m.threads, 1, 256);
    r.get("pool_min_cells", m.pool_min_cells, 0, 1 << 20);
    r.get("pool_choose_scans", m.pool_choose_scans, 0, terrain::kMaxPoolChooseScans);
    r.get("seed", m.seed);
    r.get("runs", m.runs, 1, terrain::kMaxRuns);
    r.get("warm_start", m.warm_start);
    r.require(m.t_end <= m.t_start, "t_end", "must not exceed t_start");
    r.finish();
  }
  {
    MapReader r = root.sub("model");
    r.get_path("path", c.model.path);
    r.finish();
  }
}

}  // namespace terraind::config::detail
