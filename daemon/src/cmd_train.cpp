// terraind train --config FILE --label-map FILE --scan A.bin --labels A.label [...] --out FILE
// Learns the per-label Gaussians of the configured features (thesis 4.3.3).
#include <iostream>

#include "labelled_scans.hpp"
#include "terraind/config/config.hpp"
#include "terraind/config/label_map.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/terrain_setup.hpp"

namespace terraind::cmd {

int train(int argc, char** argv) {
  cli::Args args("train", "learn the feature model (per-label Gaussians) from labelled scans",
                 {{"config", true, false, true, "FILE", "configuration (grid, features)"},
                  {"label-map", true, false, true, "FILE", "label map (config/labels/*.yaml)"},
                  {"scan", true, true, false, "A.bin", "labelled scan (KITTI layout)"},
                  {"labels", true, true, false, "A.label", "its labels (SemanticKITTI layout)"},
                  {"sequence", true, true, false, "DIR", "every scan of DIR/velodyne with DIR/labels"},
                  {"half", true, false, false, "x+|x-|y+|y-", "train on one side of the vertical plane through the sensor"},
                  {"out", true, false, true, "FILE", "model file to write"},
                  {"set", true, true, false, "KEY=VALUE", "override a configuration key"}});
  if (!args.parse(argc, argv, 2)) return 0;
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const terrain::LabelMap map = config::load_label_map(args.get("label-map"));
  const auto scans = detail::labelled_scans(args, "train");
  const std::string half = detail::check_half(args, "train");
  const terrain::Model features = setup::feature_set(cfg);
  terrain::TerrainClassifier classifier(setup::classifier_config(cfg), features);
  terrain::Trainer trainer(features, cfg.features.train_min_purity);
  for (const auto& s : scans) {
    const auto pts = files::read_kitti_scan(s.scan);
    auto cls = files::read_label_classes(s.labels);
    if (cls.size() != pts.size()) {
      throw std::runtime_error(s.labels.string() + ": " + std::to_string(cls.size()) + " labels for " +
                               std::to_string(pts.size()) + " points in " + s.scan.string());
    }
    detail::keep_half(half, pts, cls, map, "train");
    classifier.compute_features(pts);
    trainer.add_scan(classifier, cls, map);
  }
  const terrain::Model model = trainer.finish();
  config::ModelInfo info;
  info.scans = static_cast<long>(scans.size());
  info.label_map = map.name;
  info.min_purity = cfg.features.train_min_purity;
  for (int l = 1; l <= 3; ++l) info.cells[static_cast<std::size_t>(l)] = trainer.cells(static_cast<Terrain>(l));
  config::save_model_file(args.get("out"), model, info);
  std::cout << "trained on " << scans.size() << " scans: " << info.cells[1] << " street, "
            << info.cells[2] << " rough, " << info.cells[3] << " obstacle cells -> "
            << args.get("out") << "\n";
  return 0;
}

}  // namespace terraind::cmd
