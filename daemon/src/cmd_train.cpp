// terraind train --config FILE --label-map FILE --scan A.bin --labels A.label [...] --out FILE
// Learns the per-label Gaussians of the configured features (thesis 4.3.3).
#include <cmath>
#include <fstream>
#include <iostream>

#include "labelled_scans.hpp"
#include "terraind/config/config.hpp"
#include "terraind/config/label_map.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/terrain_setup.hpp"

namespace terraind::cmd {

namespace {

// One CSV row per labelled cell with features: the data behind the model (docs/terrain.md).
void dump_cells(std::ofstream& o, long scan, const terrain::TerrainClassifier& cl,
                std::span<const std::uint16_t> cls, const terrain::LabelMap& map) {
  const int cells = cl.grid().geometry.num_cells();
  std::vector<std::array<int, 4>> votes(static_cast<std::size_t>(cells), {0, 0, 0, 0});
  const auto pc = cl.point_cells();
  for (std::size_t i = 0; i < pc.size() && i < cls.size(); ++i) {
    const int t = map.of(cls[i]);
    if (pc[i] >= 0 && t > 0) ++votes[static_cast<std::size_t>(pc[i])][static_cast<std::size_t>(t)];
  }
  const auto& g = cl.grid().geometry;
  for (int c = 0; c < cells; ++c) {
    const auto& v = votes[static_cast<std::size_t>(c)];
    const int total = v[1] + v[2] + v[3];
    if (total == 0 || !cl.has_features(c)) continue;
    int best = 1;
    for (int l = 2; l <= 3; ++l) if (v[static_cast<std::size_t>(l)] > v[static_cast<std::size_t>(best)]) best = l;
    const double x = g.center_m(c % g.cells), y = g.center_m(c / g.cells);
    o << scan << "," << best << "," << static_cast<double>(v[static_cast<std::size_t>(best)]) / total << ","
      << cl.cell_count(c) << "," << std::sqrt(x * x + y * y);
    for (float f : cl.all_features(c)) o << "," << f;
    o << "," << x << "," << y << "," << (cl.ground_reached(c) ? 1 : 0) << "\n";
  }
}

}  // namespace

int train(int argc, char** argv) {
  cli::Args args(
      "train", "learn the feature model (per-label Gaussians) from labelled scans",
      detail::concat(
          {{{"config", true, false, true, "FILE", "configuration (grid, features)"}},
           detail::labelled_scan_options("train on one side of the vertical plane through the sensor"),
           {{"out", true, false, true, "FILE", "model file to write"},
            {"dump", true, false, false, "FILE.csv", "also write every labelled cell's label, point count, range and features"},
            {"set", true, true, false, "KEY=VALUE", "override a configuration key"}}}));
  if (!args.parse(argc, argv, 2)) return 0;
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const terrain::LabelMap map = config::load_label_map(args.get("label-map"));
  const auto scans = detail::labelled_scans(args, "train");
  const std::string half = detail::check_half(args, "train");
  const terrain::Model features = setup::feature_set(cfg);
  terrain::TerrainClassifier classifier(setup::classifier_config(cfg), features);
  terrain::Trainer trainer(features, cfg.features.train_min_purity, cfg.features.train_components);
  std::ofstream dump;
  if (args.has("dump")) {
    dump.open(args.get("dump"));
    if (!dump) throw std::runtime_error(args.get("dump") + ": cannot create");
    dump << "scan,label,purity,points,range_m";
    for (int k = 0; k < terrain::kNumFeatureKinds; ++k) dump << "," << terrain::feature_name(static_cast<terrain::Feature>(k));
    dump << ",x_m,y_m,ground_reached\n";
  }
  long scan_index = 0;
  std::size_t bad_intensity = 0, beyond_range = 0;  // corrupt returns, left out of training
  for (const auto& s : scans) {
    const auto pts = files::read_kitti_scan(s.scan);
    auto cls = files::read_label_classes(s.labels);
    if (cls.size() != pts.size()) {
      throw std::runtime_error(s.labels.string() + ": " + std::to_string(cls.size()) + " labels for " +
                               std::to_string(pts.size()) + " points in " + s.scan.string());
    }
    detail::keep_half(half, pts, cls, map, "train");
    classifier.compute_features(pts);
    bad_intensity += classifier.stats().bad_intensity;
    beyond_range += classifier.stats().beyond_range;
    trainer.add_scan(classifier, cls, map);
    if (dump.is_open()) dump_cells(dump, scan_index, classifier, cls, map);
    ++scan_index;
  }
  const terrain::Model model = trainer.finish();
  config::ModelInfo info;
  info.scans = static_cast<long>(scans.size());
  info.label_map = map.name;
  info.min_purity = cfg.features.train_min_purity;
  for (int l = 1; l <= 3; ++l) info.cells[static_cast<std::size_t>(l)] = trainer.cells(static_cast<Terrain>(l));
  config::save_model_file(args.get("out"), model, info);
  if (bad_intensity > 0 || beyond_range > 0) {
    std::cout << "warning: " << bad_intensity << " returns with an intensity outside 0-1e6 or not a number and "
              << beyond_range << " more than 1 km out were left out of training\n";
  }
  std::cout << "trained on " << scans.size() << " scans: " << info.cells[1] << " street, "
            << info.cells[2] << " rough, " << info.cells[3] << " obstacle cells -> "
            << args.get("out") << "\n";
  return 0;
}

}  // namespace terraind::cmd
