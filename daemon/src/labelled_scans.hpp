// Internal: the labelled scans named on the train / eval command lines.
#pragma once

#include <algorithm>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include "terraind/daemon/args.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain/labels.hpp"

namespace terraind::cmd::detail {

struct LabelledScan {
  std::filesystem::path scan;
  std::filesystem::path labels;
};

/// The options train and eval share: the label map, the labelled scans (--sequence, --scan /
/// --labels) and --half, whose help says what the command does with the half it names.
inline std::vector<cli::OptionSpec> labelled_scan_options(const std::string& half_help) {
  return {{"label-map", true, false, true, "FILE", "label map (config/labels/*.yaml)"},
          {"sequence", true, true, false, "DIR", "every scan of DIR/velodyne with DIR/labels"},
          {"scan", true, true, false, "A.bin", "labelled scan (KITTI layout)"},
          {"labels", true, true, false, "A.label", "its labels (SemanticKITTI layout)"},
          {"half", true, false, false, "x+|x-|y+|y-", half_help}};
}

/// The lists one after another, in order (a command's own options around the shared ones).
inline std::vector<cli::OptionSpec> concat(std::initializer_list<std::vector<cli::OptionSpec>> lists) {
  std::vector<cli::OptionSpec> all;
  for (const auto& l : lists) all.insert(all.end(), l.begin(), l.end());
  return all;
}

/// --scan/--labels pairs in order, and every velodyne/NNNNNN.bin with labels/NNNNNN.label of
/// each --sequence DIR (sorted by name).
inline std::vector<LabelledScan> labelled_scans(const cli::Args& args, const std::string& command) {
  std::vector<LabelledScan> out;
  const auto scans = args.all("scan");
  const auto labels = args.all("labels");
  if (scans.size() != labels.size()) {
    throw cli::UsageError(command + ": " + std::to_string(scans.size()) + " --scan but " +
                          std::to_string(labels.size()) + " --labels (give one --labels per --scan)");
  }
  for (std::size_t i = 0; i < scans.size(); ++i) out.push_back({scans[i], labels[i]});
  if (args.has("sequence")) {
    for (const auto& dir : args.all("sequence")) {
      const std::filesystem::path vel = std::filesystem::path(dir) / "velodyne";
      if (!std::filesystem::is_directory(vel)) {
        throw cli::UsageError(command + ": --sequence " + dir + ": no velodyne/ folder");
      }
      std::vector<std::filesystem::path> bins;
      for (const auto& e : std::filesystem::directory_iterator(vel)) {
        if (e.path().extension() == ".bin") bins.push_back(e.path());
      }
      std::sort(bins.begin(), bins.end());
      for (const auto& b : bins) {
        auto lab = std::filesystem::path(dir) / "labels" / b.filename();
        lab.replace_extension(".label");
        if (!std::filesystem::exists(lab)) {
          throw cli::UsageError(command + ": --sequence " + dir + ": " + lab.string() + " missing");
        }
        out.push_back({b, lab});
      }
    }
  }
  if (out.empty()) throw cli::UsageError(command + ": no labelled scans (--scan/--labels or --sequence)");
  return out;
}

/// --half: keep one side of the vertical plane through the sensor (x+, x-, y+, y-).
/// Points on the other side get an ignored class id.
inline void keep_half(const std::string& half, const std::vector<Point>& pts,
                      std::vector<std::uint16_t>& classes, const terrain::LabelMap& map,
                      const std::string& command) {
  if (half.empty()) return;
  int ignored = -1;
  for (int id = 0; id < 65536 && ignored < 0; ++id) {
    if (map.of(static_cast<std::uint16_t>(id)) == terrain::LabelMap::kIgnored) ignored = id;
  }
  if (ignored < 0) throw cli::UsageError(command + ": --half needs a label map with an ignored id");
  for (std::size_t i = 0; i < pts.size() && i < classes.size(); ++i) {
    const float v = (half[0] == 'x') ? pts[i].x_m : pts[i].y_m;
    const bool keep = half[1] == '+' ? v >= 0.0F : v < 0.0F;
    if (!keep) classes[i] = static_cast<std::uint16_t>(ignored);
  }
}

inline std::string check_half(const cli::Args& args, const std::string& command) {
  const std::string h = args.opt("half").value_or("");
  if (!h.empty() && h != "x+" && h != "x-" && h != "y+" && h != "y-") {
    throw cli::UsageError(command + ": --half must be x+, x-, y+ or y- (got '" + h + "')");
  }
  return h;
}

}  // namespace terraind::cmd::detail
