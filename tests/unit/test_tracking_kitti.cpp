// The moving-object tracker on the SemanticKITTI sequences (ten consecutive scans each), with
// the shipped KITTI configuration and model and the ICP egomotion, scored against the moving
// classes' instance labels (tools/moving_objects.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"
#include "terraind/config/model_file.hpp"
#include "terraind/daemon/grid_files.hpp"
#include "terraind/daemon/terrain_setup.hpp"
#include "terraind/hal/scan_folder_source.hpp"
#include "terraind/pipeline/egomotion/scan_matcher.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"
#include "terraind/pipeline/tracking/objects.hpp"
#include "terraind/pipeline/tracking/tracker.hpp"
#include "test_data.hpp"
#include "tools/moving_objects.hpp"
#include "tools/road_follow.hpp"

namespace {
namespace t = terraind::test;
namespace ego = terraind::egomotion;
namespace tk = terraind::tracking;

struct SequenceResult {
  t::MovingScore score;
  long detections = 0;
};

/// The row of docs/tracking.md's evaluation table whose first cell is `key`: its cells, with
/// the bold marks taken out; empty when there is none.
std::vector<std::string> docs_row(const std::string& key) {
  std::ifstream f(t::source_dir() / "docs/tracking.md");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("| " + key + " |", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|')) {
      std::string c;
      for (const char ch : cell) {
        if (ch != '*') c += ch;
      }
      const auto b = c.find_first_not_of(' ');
      const auto e = c.find_last_not_of(' ');
      cells.push_back(b == std::string::npos ? "" : c.substr(b, e - b + 1));
    }
    return cells;
  }
  return {};
}

/// docs/tracking.md's row for `key` must hold these counts: TP, FP, FN and, in its last cell,
/// "TP / FP" without the motion evidence.
void expect_docs_row(const std::string& key, const t::MovingScore& with, const t::MovingScore& without) {
  const std::vector<std::string> row = docs_row(key);
  ASSERT_GE(row.size(), 8U) << "docs/tracking.md has no evaluation row for " << key;
  EXPECT_EQ(row[2], std::to_string(with.tp)) << "docs/tracking.md, row " << key << ": TP";
  EXPECT_EQ(row[3], std::to_string(with.fp)) << "docs/tracking.md, row " << key << ": FP";
  EXPECT_EQ(row[4], std::to_string(with.fn)) << "docs/tracking.md, row " << key << ": FN";
  const std::string bare = std::to_string(without.tp) + " / " + std::to_string(without.fp);
  EXPECT_EQ(row[7].substr(0, bare.size()), bare) << "docs/tracking.md, row " << key << ": without the evidence";
}

SequenceResult run_sequence(const std::string& seq, bool verbose, bool with_evidence = true) {
  const auto cfg = terraind::config::load_file(t::source_dir() / "config/examples/hdl64e-kitti.yaml", {});
  terraind::terrain::TerrainClassifier c(
      terraind::setup::classifier_config(cfg),
      terraind::config::load_model_file(t::source_dir() / "config/models/hdl64e-semantickitti.yaml"));
  const auto dir = t::data("semantickitti/sequences/" + seq);
  const terraind::hal::ScanFolderSource folder({.path = dir});  // the scans' times.txt stamps
  ego::ScanMatcher matcher({}, 200000);
  tk::ObjectExtractor ex(c.config().geometry, {}, 200000);
  tk::Tracker tracker({});
  tk::ChangeMaps change(c.config().geometry);
  SequenceResult r;
  const double half = 0.5 * c.config().geometry.size_m();
  for (int k = 0; k < 10; ++k) {
    const auto pts = t::kitti_scan(dir, k);
    char name[32];
    std::snprintf(name, sizeof name, "labels/%06d.label", k);
    const auto labels = t::read_raw_labels(dir / name);
    const ego::MotionEstimate& m = matcher.match(pts);
    c.compute_features(pts);
    const auto dets = ex.extract(pts, c);
    r.detections += static_cast<long>(dets.size());
    const std::int64_t stamp = folder.info(static_cast<std::size_t>(k)).stamp_ns;
    const ego::Pose2d* motion = m.status == ego::MotionStatus::Ok ? &m.previous_from_current : nullptr;
    change.update(ex, c, motion);
    if (with_evidence) tracker.update(dets, stamp, motion, &ex, &change);
    else tracker.update(dets, stamp, motion);
    const auto truth = t::moving_truth(pts, labels, 10, half);
    if (verbose) {
      for (const auto& o : truth) {
        double best = 1e9;
        const tk::Detection* bd = nullptr;
        for (const auto& d : dets) {
          const double dd = std::hypot(d.x_m - o.x, d.y_m - o.y);
          if (dd < best) { best = dd; bd = &d; }
        }
        std::printf("seq %s scan %d truth cls %u inst %u pts %d (%.1f,%.1f): nearest det %.2f m %s l %.1f w %.1f top %.1f\n",
                    seq.c_str(), k, o.cls, o.instance, o.points, o.x, o.y, best,
                    bd ? tk::to_string(bd->cls) : "-", bd ? bd->length_m : 0.0, bd ? bd->width_m : 0.0, bd ? bd->top_m : 0.0);
      }
    }
    if (k >= 2) {
      char tag[32];
      std::snprintf(tag, sizeof tag, "seq %s scan %d", seq.c_str(), k);
      t::score_moving(tracker, truth, 2.5, half, r.score, false, tag);
      if (verbose) {
        for (const tk::Track& tr : tracker.tracks()) {
          if (!tr.moving) continue;
          const ego::Pose2d at = tracker.current_pose(tr);
          const double x = at.x_m, y = at.y_m;
          std::map<unsigned, int> hist;
          for (std::size_t i = 0; i < pts.size(); ++i) {
            if (std::hypot(pts[i].x_m - x, pts[i].y_m - y) < 1.5 && pts[i].z_m > -1.4) ++hist[labels[i] & 0xFFFF];
          }
          unsigned best = 0; int bn = 0;
          for (auto [k2, v] : hist) if (v > bn) { bn = v; best = k2; }
          std::printf("%s track %u %s at (%.1f, %.1f) v %.1f hits %d ev %d l %.1f w %.1f: class %u (%d pts)\n", tag, tr.id,
                      tk::to_string(tr.cls), x, y, tr.speed(), tr.hits, tr.evidence, tr.length_m, tr.width_m, best, bn);
        }
      }
    }
  }
  return r;
}

}  // namespace

// Scored from each sequence's third scan on (a track needs three detections), inside the
// 60x60 m grid, truth objects with 10 points or more, matched within 2.5 m. Measured: TP 40,
// FP 15, FN 26 (P 0.727, R 0.606), all 15 FP on the country road (03); without the motion
// evidence TP 44, FP 229 (P 0.161): every wobbling bush and wall "moves". Most misses are cars
// at the grid's edge that enter in the last scans of a ten-scan sequence, or merge with the
// verge into a cluster over 12 m.
TEST(TrackingKitti, MovingObjectsOfTheFiveSequences) {
  const bool verbose = std::getenv("TERRAIND_TRACK_VERBOSE") != nullptr;
  t::MovingScore all, bare;
  long seq03_fp = 0;
  for (const char* seq : {"00", "01", "03", "04", "10"}) {
    const SequenceResult r = run_sequence(seq, verbose);
    const SequenceResult b = run_sequence(seq, false, false);
    std::printf("[ seq %s ] detections %ld; moving TP %ld FP %ld FN %ld (P %.3f R %.3f); without the motion "
                "evidence TP %ld FP %ld FN %ld\n",
                seq, r.detections, r.score.tp, r.score.fp, r.score.fn, r.score.precision(), r.score.recall(),
                b.score.tp, b.score.fp, b.score.fn);
    all.tp += r.score.tp;
    all.fp += r.score.fp;
    all.fn += r.score.fn;
    all.position_error_sum += r.score.position_error_sum;
    bare.tp += b.score.tp;
    bare.fp += b.score.fp;
    bare.fn += b.score.fn;
    if (std::string(seq) == "03") seq03_fp = r.score.fp;
    expect_docs_row(seq, r.score, b.score);
  }
  std::printf("[ all ] moving TP %ld FP %ld FN %ld (P %.3f R %.3f), mean position error %.2f m; without the "
              "evidence P %.3f R %.3f\n",
              all.tp, all.fp, all.fn, all.precision(), all.recall(),
              all.tp > 0 ? all.position_error_sum / static_cast<double>(all.tp) : 0.0, bare.precision(), bare.recall());
  expect_docs_row("all", all, bare);  // the table in docs/tracking.md "Evaluation" is this run's
  EXPECT_GE(all.precision(), 0.65);
  EXPECT_GE(all.recall(), 0.55);
  EXPECT_LT(bare.precision(), all.precision() - 0.3);  // the evidence is what keeps clutter out
  EXPECT_LE(seq03_fp, 25);  // the country road: no moving object, vegetation all along
}
