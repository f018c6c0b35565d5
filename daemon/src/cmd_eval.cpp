// terraind eval --config FILE --model FILE --label-map FILE (--sequence DIR | --scan A.bin
//               --labels A.label ...) [--json FILE]
// Classifies labelled scans and prints the thesis' tables (4.4 Tables 4.1 and 4.3, 4.6
// Tables 4.5-4.7) and the point-wise ground-vs-obstacle figures, counted exactly as
// ../shared/tools/score_terrain.py counts them.
#include <cstdio>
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

constexpr const char* kNames[] = {"Unknown", "Street", "Rough", "Obstacle"};

struct Runtimes {
  terrain::RuntimeStats total, cpu, bin, features, problem, mrf, points;
  long points_total = 0, self_filtered = 0, dropped = 0;  // input points, and those not classified
  long bad_intensity = 0;  // returns with an intensity outside 0-1e6 or not a number (Unknown)
  long beyond_range = 0;   // returns over 1 km out along an axis (Unknown)
  long intensity_mismatch = 0;  // scans whose mean intensity is outside the model's range
  long intensity_dropped = 0;   // ... classified without the intensity features
  long intensity_rescaled = 0;  // ... or with their intensities rescaled to the model's mean
  terrain::RuntimeStats rescale;  // the factors of the rescaled scans
};

void print_tables(const terrain::Evaluator& ev, const Runtimes& rt, const std::string& grid_desc) {
  char b[256];
  const auto& g = ev.ground_pointwise;
  std::printf("%ld frames, grid %s\n", ev.frames, grid_desc.c_str());
  std::printf("%ld points, %ld inside the self-filter box (Unknown), %ld beyond max_points (Unknown)\n\n",
              rt.points_total, rt.self_filtered, rt.dropped);
  if (rt.bad_intensity > 0) std::printf("warning: %ld returns with an intensity outside 0-1e6 or not a number (Unknown)\n\n", rt.bad_intensity);
  if (rt.beyond_range > 0) {
    std::printf("warning: %ld returns more than 1 km from the sensor along an axis (Unknown)\n\n", rt.beyond_range);
  }
  if (rt.intensity_mismatch > 0) {
    std::printf("warning: %ld scans with a mean intensity outside the model's intensity range "
                "(features.intensity_scale, or a model trained for another sensor)%s\n\n",
                rt.intensity_mismatch, rt.intensity_dropped > 0 ? "; classified without their intensity features" : "");
    if (rt.intensity_rescaled > 0) {
      std::printf("warning: %ld of them classified with their intensities rescaled to the model's training mean "
                  "(factor %.4g to %.4g)\n\n",
                  rt.intensity_rescaled, rt.rescale.min, rt.rescale.max);
    }
  }
  std::printf("Point-wise ground vs obstacle inside 40x40 m: P %.4f R %.4f F1 %.4f (TP %ld FP %ld FN %ld)\n\n",
              g.precision(), g.recall(), g.f1(), g.tp, g.fp, g.fn);
  std::printf("Thesis 4.6 (Tables 4.5-4.7), central 60x60 m:\n");
  std::printf("%-9s | %-48s | %-48s\n", "Label", "Point-wise", "Cell-wise");
  std::printf("%-9s | %10s %10s %10s %7s %7s | %10s %10s %10s %7s %7s\n", "", "TP", "FP", "FN",
              "Prec.", "Recall", "TP", "FP", "FN", "Prec.", "Recall");
  for (int l : {3, 1, 2}) {
    const auto& p = ev.pointwise[static_cast<std::size_t>(l)];
    const auto& c = ev.cellwise[static_cast<std::size_t>(l)];
    std::snprintf(b, sizeof b, "%-9s | %10ld %10ld %10ld %7.3f %7.3f | %10ld %10ld %10ld %7.3f %7.3f", kNames[l],
                  p.tp, p.fp, p.fn, p.precision(), p.recall(), c.tp, c.fp, c.fn, c.precision(), c.recall());
    std::printf("%s\n", b);
  }
  std::printf("cells scored: %ld, agreement %.3f\n\n", ev.cells_scored,
              ev.cells_scored > 0 ? static_cast<double>(ev.cells_agree) / static_cast<double>(ev.cells_scored) : 0.0);
  std::printf("Table 4.1 style (cell-wise, one label against the rest):\n");
  for (int l : {1, 2, 3}) {
    const auto& c = ev.cellwise[static_cast<std::size_t>(l)];
    std::printf("  %-8s TPR %5.1f %%  FPR %5.1f %%\n", kNames[l], 100.0 * c.recall(), 100.0 * c.fpr());
  }
  std::printf("\nTable 4.3 style runtime per scan [ms]:\n");
  std::printf("  %-18s %8s %8s %8s %8s\n", "stage", "mean", "std", "max", "min");
  const std::pair<const char*, const terrain::RuntimeStats*> rows[] = {
      {"total (wall)", &rt.total}, {"total (CPU)", &rt.cpu}, {"bin", &rt.bin}, {"features", &rt.features},
      {"problem", &rt.problem}, {"mrf", &rt.mrf}, {"per-point", &rt.points}};
  for (const auto& [name, s] : rows) {
    std::printf("  %-18s %8.2f %8.2f %8.2f %8.2f\n", name, s->mean(), s->stddev(), s->max, s->min);
  }
}

void write_json(const std::string& file, const terrain::Evaluator& ev, const Runtimes& rt) {
  std::ofstream o(file);
  if (!o) throw std::runtime_error(file + ": cannot create");
  const auto& g = ev.ground_pointwise;
  char b[128];
  auto num = [&b](double v) {
    std::snprintf(b, sizeof b, "%.6f", v);
    return std::string(b);
  };
  o << "{\n  \"frames\": " << ev.frames << ",\n";
  o << "  \"pw_P\": " << num(g.precision()) << ", \"pw_R\": " << num(g.recall()) << ", \"pw_f1\": " << num(g.f1())
    << ",\n  \"pw_counts\": {\"tp\": " << g.tp << ", \"fp\": " << g.fp << ", \"fn\": " << g.fn << "},\n";
  for (int l : {1, 2, 3}) {
    const auto& c = ev.cellwise[static_cast<std::size_t>(l)];
    o << "  \"" << kNames[l] << "_P\": " << num(c.precision()) << ", \"" << kNames[l] << "_R\": " << num(c.recall())
      << ",\n";
  }
  o << "  \"intensity_mismatch_scans\": " << rt.intensity_mismatch << ",\n";
  o << "  \"intensity_rescaled_scans\": " << rt.intensity_rescaled << ",\n";
  o << "  \"points\": " << rt.points_total << ", \"self_filtered\": " << rt.self_filtered
    << ", \"dropped\": " << rt.dropped << ",\n";
  o << "  \"cells_scored\": " << ev.cells_scored << ", \"cells_agree\": " << ev.cells_agree << ",\n";
  for (const char* kind : {"cellwise", "pointwise"}) {
    const auto& arr = std::string(kind) == "cellwise" ? ev.cellwise : ev.pointwise;
    o << "  \"" << kind << "\": {";
    for (int l : {1, 2, 3}) {
      const auto& c = arr[static_cast<std::size_t>(l)];
      o << (l > 1 ? ", " : "") << "\"" << kNames[l] << "\": {\"tp\": " << c.tp << ", \"fp\": " << c.fp
        << ", \"fn\": " << c.fn << ", \"tn\": " << c.tn << ", \"precision\": " << num(c.precision())
        << ", \"recall\": " << num(c.recall()) << ", \"tpr\": " << num(c.recall()) << ", \"fpr\": " << num(c.fpr())
        << "}";
    }
    o << "},\n";
  }
  auto rs = [&](const terrain::RuntimeStats& s) {
    return "{\"mean\": " + num(s.mean()) + ", \"std\": " + num(s.stddev()) + ", \"min\": " + num(s.min) +
           ", \"max\": " + num(s.max) + "}";
  };
  o << "  \"runtime_ms\": {\"total\": " << rs(rt.total) << ", \"cpu\": " << rs(rt.cpu) << ", \"bin\": " << rs(rt.bin)
    << ", \"features\": " << rs(rt.features) << ", \"problem\": " << rs(rt.problem) << ", \"mrf\": " << rs(rt.mrf)
    << ", \"points\": " << rs(rt.points) << "}\n}\n";
}

}  // namespace

int eval(int argc, char** argv) {
  cli::Args args("eval", "classify labelled scans and print the thesis' evaluation tables",
                 detail::concat({{{"config", true, false, true, "FILE", "configuration (grid, features, mrf)"},
                                  {"model", true, false, true, "FILE", "trained feature model"}},
                                 detail::labelled_scan_options("score only one side of the vertical plane through the sensor"),
                                 {{"json", true, false, false, "FILE", "also write the figures as JSON"},
                                  {"set", true, true, false, "KEY=VALUE", "override a configuration key"}}}));
  if (!args.parse(argc, argv, 2)) return 0;
  const config::Config cfg = config::load_file(args.get("config"), args.all("set"));
  const terrain::Model model = config::load_model_file(args.get("model"));
  const terrain::LabelMap map = config::load_label_map(args.get("label-map"));
  const auto scans = detail::labelled_scans(args, "eval");
  const std::string half = detail::check_half(args, "eval");
  terrain::TerrainClassifier classifier(setup::classifier_config(cfg), model);
  terrain::Evaluator ev;
  Runtimes rt;
  std::vector<std::uint8_t> out;
  for (const auto& s : scans) {
    const auto pts = files::read_kitti_scan(s.scan);
    auto cls = files::read_label_classes(s.labels);
    if (cls.size() != pts.size()) {
      throw std::runtime_error(s.labels.string() + ": " + std::to_string(cls.size()) + " labels for " +
                               std::to_string(pts.size()) + " points in " + s.scan.string());
    }
    out.assign(pts.size(), 0);
    const auto& st = classifier.classify(pts, out);
    rt.total.add(st.times.total_ms);
    rt.cpu.add(st.times.cpu_ms);
    rt.bin.add(st.times.bin_ms);
    rt.features.add(st.times.features_ms);
    rt.problem.add(st.times.problem_ms);
    rt.mrf.add(st.times.mrf_ms);
    rt.points.add(st.times.points_ms);
    rt.points_total += static_cast<long>(st.points);
    rt.self_filtered += static_cast<long>(st.self_filtered);
    rt.dropped += static_cast<long>(st.dropped);
    rt.bad_intensity += static_cast<long>(st.bad_intensity);
    rt.beyond_range += static_cast<long>(st.beyond_range);
    rt.intensity_mismatch += st.intensity_out_of_model_range ? 1 : 0;
    rt.intensity_dropped += st.intensity_features_dropped ? 1 : 0;
    if (st.intensity_rescale_scans > 0) {
      ++rt.intensity_rescaled;
      rt.rescale.add(st.intensity_rescale);
    }
    detail::keep_half(half, pts, cls, map, "eval");
    ev.add_frame(pts, cls, out, classifier.grid(), map);
  }
  char desc[96];
  std::snprintf(desc, sizeof desc, "%dx%d cells of %.5f m%s%s", classifier.grid().geometry.cells,
                classifier.grid().geometry.cells, classifier.grid().geometry.cell_m,
                half.empty() ? "" : ", scored half ", half.c_str());
  print_tables(ev, rt, desc);
  if (args.has("json")) write_json(args.get("json"), ev, rt);
  return 0;
}

}  // namespace terraind::cmd
