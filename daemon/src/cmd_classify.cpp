// terraind classify --config FILE --model FILE --in SCAN.bin --points-out FILE.u8
//                   --grid-out PREFIX
#include <iostream>

#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/terrain_setup.hpp"

namespace terraind::cmd {

int classify(int argc, char** argv) {
  cli::Args args("classify", "classify one KITTI-layout scan into per-point labels and a grid",
                 {{"config", true, false, true, "FILE", "configuration (grid, features, mrf, mounting pose)"},
                  {"model", true, false, true, "FILE", "trained feature model (config/models/*.yaml)"},
                  {"in", true, false, true, "SCAN.bin", "scan: float32 x, y, z, intensity per point"},
                  {"points-out", true, false, true, "FILE.u8", "per-point labels, one byte per point"},
                  {"grid-out", true, false, true, "PREFIX", "writes PREFIX.pgm, PREFIX.yaml, PREFIX.png"},
                  {"set", true, true, false, "KEY=VALUE", "override a configuration key"}});
  if (!args.parse(argc, argv, 2)) return 0;
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const terrain::Model model = config::load_model_file(args.get("model"));
  const auto points = files::read_kitti_scan(args.get("in"));
  terrain::TerrainClassifier classifier(setup::classifier_config(cfg), model);
  std::vector<std::uint8_t> labels(points.size());
  const auto& st = classifier.classify(points, labels);
  files::write_point_labels(args.get("points-out"), labels);
  files::write_grid_files(args.get("grid-out"), classifier.grid());
  std::cout << "classified " << st.points << " points (" << st.in_grid << " in the grid, "
            << st.no_return << " without return, " << st.self_filtered << " self-filtered, ";
  if (st.bad_intensity > 0) std::cout << st.bad_intensity << " with an intensity outside 0-1e6 or not a number, ";
  if (st.beyond_range > 0) std::cout << st.beyond_range << " more than 1 km out, ";
  std::cout << st.dropped << " dropped), "
            << st.data_cells << " cells with features, scan-line stride " << classifier.scanline_stride();
  if (classifier.ring_count() > 0) std::cout << " (" << classifier.ring_count() << " rings)";
  std::cout << ", " << st.sweeps << " sweeps";
  if (classifier.config().runs > 1) {
    std::cout << " in " << classifier.config().runs << " runs (" << st.disputed_cells << " cells disputed)";
  }
  std::cout << " on " << st.sampler_threads << (st.sampler_threads == 1 ? " thread" : " threads");
  std::cout << ", " << st.times.total_ms << " ms (" << st.times.cpu_ms << " ms CPU)\n";
  if (st.intensity_out_of_model_range) {
    std::cerr << "terraind classify: warning: mean intensity " << st.mean_intensity
              << " is outside the model's intensity range: set features.intensity_scale, or use a "
                 "model trained for this sensor"
              << (st.intensity_features_dropped ? " (classified without its intensity features)" : "");
    if (st.intensity_rescale_scans > 0) {
      std::cerr << " (classified with its intensities times " << st.intensity_rescale
                << ", rescaled to the model's training mean)";
    }
    std::cerr << "\n";
  }
  return 0;
}

}  // namespace terraind::cmd
