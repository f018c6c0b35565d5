// `terraind classify` on real labelled scans, then `terraind eval` and the independent scorer
// (../shared/tools/score_terrain.py) on the same scans: both must give the same figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "terraind/config/model_file.hpp"
#include "test_data.hpp"

namespace {

namespace fs = std::filesystem;

std::string run(const std::string& cmd, int& status) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) {
    status = -1;
    return out;
  }
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  status = pclose(p);
  return out;
}

// "key": number pairs of a flat JSON text (enough for the scorer's RESULT line and the
// top-level figures of eval's JSON).
std::map<std::string, double> numbers(const std::string& text) {
  std::map<std::string, double> m;
  const std::regex re("\"([A-Za-z_0-9]+)\": ([-0-9.eE+]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) {
    if (m.count((*it)[1]) == 0) m[(*it)[1]] = std::stod((*it)[2]);
  }
  return m;
}

std::string python() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"; }

using Scans = std::vector<std::pair<fs::path, fs::path>>;  // scan .bin, its .label

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// `terraind classify` once per scan into dir (the grid-image checkers' protocol), then the
// independent scorer over all of them: its RESULT figures into `figures`.
void classify_and_score(const std::string& config, const std::string& model, const std::string& dataset,
                        const Scans& scans, const fs::path& dir, std::map<std::string, double>& figures,
                        std::string& scored) {
  const std::string bin = TERRAIND_BINARY;
  const fs::path src = terraind::test::source_dir();
  std::string score_args;
  int i = 0;
  for (const auto& [scan, label] : scans) {
    char name[32];
    std::snprintf(name, sizeof name, "p%d.u8", i);
    const fs::path u8 = dir / name;
    std::snprintf(name, sizeof name, "g%d", i);
    const fs::path grid = dir / name;
    int st = 0;
    const std::string out = run(bin + " classify --config " + (src / config).string() + " --model " +
                                    (src / model).string() + " --in " + scan.string() + " --points-out " +
                                    u8.string() + " --grid-out " + grid.string(), st);
    ASSERT_EQ(st, 0) << out;
    ASSERT_TRUE(fs::exists(fs::path(grid).replace_extension(".png")));
    for (const fs::path* f : {&scan, &label, &u8, &grid}) score_args.append(" ").append(f->string());
    ++i;
  }
  int st = 0;
  scored = run(python() + " " + (terraind::test::data_dir() / "../tools/score_terrain.py").string() +
                   " --dataset " + dataset + score_args, st);
  ASSERT_EQ(st, 0) << scored;
  const auto pos = scored.find("RESULT ");
  ASSERT_NE(pos, std::string::npos) << scored;
  figures = numbers(scored.substr(pos));
  ASSERT_EQ(figures.size(), 9U) << scored;
}

void agree(const std::string& config, const std::string& model, const std::string& label_map,
           const std::string& dataset, const Scans& scans) {
  const fs::path dir = fresh_dir("terraind_scorer_" + dataset);
  std::map<std::string, double> ref;
  std::string scored;
  ASSERT_NO_FATAL_FAILURE(classify_and_score(config, model, dataset, scans, dir, ref, scored));
  const fs::path src = terraind::test::source_dir();
  std::string eval_args;
  for (const auto& [scan, label] : scans) {
    eval_args.append(" --scan ").append(scan.string()).append(" --labels ").append(label.string());
  }
  const fs::path json = dir / "eval.json";
  int st = 0;
  const std::string printed = run(std::string(TERRAIND_BINARY) + " eval --config " + (src / config).string() +
                                      " --model " + (src / model).string() + " --label-map " +
                                      (src / label_map).string() + eval_args + " --json " + json.string(),
                                  st);
  ASSERT_EQ(st, 0) << printed;
  std::ifstream in(json);
  std::stringstream ss;
  ss << in.rdbuf();
  const auto mine = numbers(ss.str());
  for (const auto& [key, value] : ref) {
    ASSERT_EQ(mine.count(key), 1U) << key;
    EXPECT_NEAR(mine.at(key), value, 2e-6) << key << "\n" << scored << "\n" << printed;
  }
  // the figures are not trivial: most ground points found, every class predicted somewhere
  EXPECT_GT(ref.at("pw_f1"), 0.8);
  EXPECT_GT(ref.at("Street_R"), 0.1);
  EXPECT_GT(ref.at("Obstacle_R"), 0.1);
  fs::remove_all(dir);
}

TEST(TerrainScorer, EvalAgreesWithScorerOnSemanticKitti) {
  const fs::path d = terraind::test::data("semantickitti/sequences");
  std::vector<std::pair<fs::path, fs::path>> scans;
  for (const char* s : {"00/000000", "03/000004", "10/000009"}) {
    const std::string seq = std::string(s).substr(0, 2), f = std::string(s).substr(3);
    scans.emplace_back(d / seq / "velodyne" / (f + ".bin"), d / seq / "labels" / (f + ".label"));
  }
  agree("config/examples/hdl64e-kitti.yaml", "config/models/hdl64e-semantickitti.yaml",
        "config/labels/semantickitti.yaml", "kitti", scans);
}

TEST(TerrainScorer, EvalAgreesWithScorerOnRellis) {
  const fs::path d = terraind::test::data("rellis3d-00000");
  agree("config/examples/rellis-os1.yaml", "config/models/os1-rellis.yaml", "config/labels/rellis3d.yaml",
        "rellis", {{d / "000104.bin", d / "000104.label"}});
}

// A folder where a scan or a label file belongs is named as such (its "size" would have been
// allocated as the scan's bytes).
TEST(TerrainClassify, AFolderForAScanIsNamed) {
  const fs::path src = terraind::test::source_dir();
  const fs::path tmp = fs::temp_directory_path() / ("terraind-classify-dir-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  int status = 0;
  const std::string out = run(std::string(TERRAIND_BINARY) + " classify --config " +
                                  (src / "config/examples/hdl64e-kitti.yaml").string() + " --model " +
                                  (src / "config/models/hdl64e-semantickitti.yaml").string() + " --in " +
                                  tmp.string() + " --points-out " + (tmp / "p.u8").string() + " --grid-out " +
                                  (tmp / "g").string(),
                              status);
  EXPECT_NE(status, 0) << out;
  EXPECT_NE(out.find(tmp.string() + ": not a regular file"), std::string::npos) << out;
  EXPECT_EQ(out.find("bad_alloc"), std::string::npos) << out;
  fs::remove_all(tmp);
}

// `terraind train --dump`: one row per labelled cell, with its features, its centre and
// whether the grown ground surface reached it (the data behind the error analyses of
// docs/terrain.md).
TEST(TerrainTrainDump, RowsNameTheirCellAndWhetherTheGroundReachedIt) {
  const fs::path dir = fresh_dir("terraind_train_dump");
  const fs::path src = terraind::test::source_dir();
  const fs::path d = terraind::test::data("semantickitti/sequences/00");
  int st = 0;
  const std::string out =
      run(std::string(TERRAIND_BINARY) + " train --config " + (src / "config/examples/hdl64e-kitti.yaml").string() +
              " --label-map " + (src / "config/labels/semantickitti.yaml").string() + " --scan " +
              (d / "velodyne/000000.bin").string() + " --labels " + (d / "labels/000000.label").string() +
              " --out " + (dir / "m.yaml").string() + " --dump " + (dir / "cells.csv").string(),
          st);
  ASSERT_EQ(st, 0) << out;
  std::ifstream in(dir / "cells.csv");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  auto split = [](const std::string& l) {
    std::vector<std::string> v;
    std::stringstream ss(l);
    for (std::string f; std::getline(ss, f, ',');) v.push_back(f);
    return v;
  };
  const auto head = split(line);
  ASSERT_GE(head.size(), 8U);
  ASSERT_EQ(head[4], "range_m");
  ASSERT_EQ(head[head.size() - 3], "x_m");
  ASSERT_EQ(head[head.size() - 2], "y_m");
  ASSERT_EQ(head[head.size() - 1], "ground_reached");
  const double cell = 0.51282, half = 0.5 * std::lround(60.0 / cell) * cell;  // the 60 m grid
  std::map<int, std::array<int, 2>> reached;  // per label: cells not reached, reached
  int rows = 0;
  while (std::getline(in, line)) {
    const auto f = split(line);
    ASSERT_EQ(f.size(), head.size()) << line;
    const double x = std::stod(f[head.size() - 3]), y = std::stod(f[head.size() - 2]);
    EXPECT_NEAR(std::hypot(x, y), std::stod(f[4]), 1e-3) << line;
    // a cell centre: half a cell off the grid lines from the grid's corner
    for (double v : {x, y}) {
      const double k = (v + half) / cell - 0.5;
      EXPECT_NEAR(k, std::round(k), 1e-3) << line;
    }
    const int r = std::stoi(f[head.size() - 1]);
    ASSERT_TRUE(r == 0 || r == 1) << line;
    ++reached[std::stoi(f[1])][static_cast<std::size_t>(r)];
    ++rows;
  }
  EXPECT_GT(rows, 3000);
  // the ground grows over the road and stops at walls, cars and tree crowns
  const auto share = [&](int label) {
    const auto& c = reached[label];
    return static_cast<double>(c[1]) / std::max(1, c[0] + c[1]);
  };
  EXPECT_GT(share(1), 0.8);  // Street
  EXPECT_LT(share(3), 0.5);  // Obstacle
  fs::remove_all(dir);
}

// `terraind train` leaves corrupt returns out and says how many: one return in 500 of a real
// scan made 1e10 m out or 1e38 m below the sensor, or given a NaN or 2e6 intensity, and the
// model is the clean scan's within a hundredth of a standard deviation (one 1e38 m return in a
// cell gave it an infinite height difference; the label's mean and sd with it).
TEST(TerrainTrain, CorruptReturnsAreLeftOutAndCounted) {
  const fs::path dir = fresh_dir("terraind_train_corrupt");
  const fs::path src = terraind::test::source_dir();
  const fs::path d = terraind::test::data("semantickitti/sequences/00");
  const fs::path clean_bin = d / "velodyne/000000.bin", labels = d / "labels/000000.label";
  std::vector<float> pts(fs::file_size(clean_bin) / sizeof(float));
  std::ifstream(clean_bin, std::ios::binary).read(reinterpret_cast<char*>(pts.data()), static_cast<std::streamsize>(pts.size() * sizeof(float)));
  long bad_intensity = 0, beyond = 0;
  for (std::size_t i = 0; i < pts.size() / 4; i += 500) {
    float* p = pts.data() + 4 * i;
    switch ((i / 500) % 4) {
      case 0: p[0] = 1e10F; ++beyond; break;
      case 1: p[2] = -1e38F; ++beyond; break;
      case 2: p[3] = std::numeric_limits<float>::quiet_NaN(); ++bad_intensity; break;
      default: p[3] = 2e6F; ++bad_intensity; break;
    }
  }
  ASSERT_GT(beyond, 100);
  std::ofstream(dir / "corrupt.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(pts.data()), static_cast<std::streamsize>(pts.size() * sizeof(float)));
  auto train = [&](const fs::path& bin, const fs::path& model) {
    int st = 0;
    const std::string out =
        run(std::string(TERRAIND_BINARY) + " train --config " + (src / "config/examples/hdl64e-kitti.yaml").string() +
                " --label-map " + (src / "config/labels/semantickitti.yaml").string() + " --scan " + bin.string() +
                " --labels " + labels.string() + " --out " + model.string(),
            st);
    EXPECT_EQ(st, 0) << out;
    return out;
  };
  const std::string said = train(dir / "corrupt.bin", dir / "corrupt.yaml");
  EXPECT_NE(said.find("warning: " + std::to_string(bad_intensity) +
                      " returns with an intensity outside 0-1e6 or not a number and " + std::to_string(beyond) +
                      " more than 1 km out were left out of training"),
            std::string::npos)
      << said;
  const std::string clean_said = train(clean_bin, dir / "clean.yaml");
  EXPECT_EQ(clean_said.find("warning"), std::string::npos) << clean_said;
  const auto corrupt = terraind::config::load_model_file(dir / "corrupt.yaml");
  const auto clean = terraind::config::load_model_file(dir / "clean.yaml");
  ASSERT_EQ(corrupt.num_features, clean.num_features);
  for (std::size_t l = 1; l <= 3; ++l) {
    for (int k = 0; k < clean.num_features; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const float sd = clean.gaussians.stddev[l][ku];
      EXPECT_NEAR(corrupt.gaussians.mean[l][ku], clean.gaussians.mean[l][ku], 0.01F * sd) << l << " " << k;
      EXPECT_NEAR(corrupt.gaussians.stddev[l][ku], sd, 0.01F * sd) << l << " " << k;
    }
  }
  fs::remove_all(dir);
}

// Every labelled SemanticKITTI scan of ../shared/data (five sequences of ten), in order.
Scans all_kitti_scans() {
  Scans scans;
  const fs::path d = terraind::test::data("semantickitti/sequences");
  for (const char* seq : {"00", "01", "03", "04", "10"}) {
    std::vector<fs::path> bins;
    for (const auto& e : fs::directory_iterator(d / seq / "velodyne")) bins.push_back(e.path());
    std::sort(bins.begin(), bins.end());
    for (const auto& b : bins) {
      scans.emplace_back(b, d / seq / "labels" / (b.stem().string() + ".label"));
    }
  }
  return scans;
}

// The shipped models on the scans they were trained on, scored as the accuracy goals are
// checked (docs/terrain.md, "Evaluation"): `terraind classify` once per scan with the example
// configuration, then the independent scorer. In-sample figures, an upper bound for unseen
// scans (the held-out ones: tests/eval/loso.py); this guards the shipped configuration and
// classifier against a change that loses a goal. KITTI's Obstacle recall is held at its
// reached level (0.933 here, 0.936 held out), under the goal of 0.97 (docs/terrain.md,
// "Where it falls short").
TEST(ShippedModels, MeetTheAccuracyGoalsOnTheirTrainingScans) {
  const Scans kitti = all_kitti_scans();
  ASSERT_EQ(kitti.size(), 50U);
  const fs::path rd = terraind::test::data("rellis3d-00000");
  struct Case {
    std::string config, model, dataset;
    Scans scans;
    double ground_f1, obstacle_r;
  };
  const Case cases[] = {
      {"config/examples/hdl64e-kitti.yaml", "config/models/hdl64e-semantickitti.yaml", "kitti", kitti, 0.985, 0.92},
      {"config/examples/rellis-os1.yaml", "config/models/os1-rellis.yaml", "rellis",
       {{rd / "000104.bin", rd / "000104.label"}}, 0.96, 0.97},
  };
  for (const Case& c : cases) {
    const fs::path dir = fresh_dir("terraind_goals_" + c.dataset);
    std::map<std::string, double> f;
    std::string scored;
    ASSERT_NO_FATAL_FAILURE(classify_and_score(c.config, c.model, c.dataset, c.scans, dir, f, scored));
    EXPECT_GE(f.at("pw_f1"), c.ground_f1) << scored;
    EXPECT_GE(f.at("Street_P"), 0.93) << scored;
    EXPECT_GE(f.at("Street_R"), 0.85) << scored;
    EXPECT_GE(f.at("Rough_P"), 0.65) << scored;
    EXPECT_GE(f.at("Rough_R"), 0.70) << scored;
    EXPECT_GE(f.at("Obstacle_P"), 0.93) << scored;
    EXPECT_GE(f.at("Obstacle_R"), c.obstacle_r) << scored;
    fs::remove_all(dir);
  }
}

// The five shipped models are what `terraind train` makes of the labelled scans with the
// example configurations: tests/eval/train_shipped.sh, the recipe the files were made with,
// runs into a scratch folder, so a change to the features, the cell-labelling rule or the fit
// that is not followed by retraining fails here. Parameters are compared to a
// relative 1e-3 (the files hold 9 digits; the mixture fit's exp and log may round differently
// on another CPU).
TEST(ShippedModels, RetrainingReproducesThem) {
#ifdef TERRAIND_SANITIZED_THREAD
  // The four-component fit of the HDL-64E model takes 40 s of CPU (three independent threads,
  // one per label) and would outrun the test's time limit under ThreadSanitizer;
  // TerrainTrainDump.* runs the same fit on one scan there.
  GTEST_SKIP() << "the shipped models are not retrained under ThreadSanitizer";
#endif
  const fs::path src = terraind::test::source_dir();
  const fs::path dir = fresh_dir("terraind_retrain");
  int st = 0;
  const std::string log = run("cd " + src.string() + " && OUT=" + dir.string() + " TERRAIND=" + TERRAIND_BINARY +
                                  " sh tests/eval/train_shipped.sh", st);
  ASSERT_EQ(st, 0) << log;
  for (const char* model : {"hdl64e-semantickitti.yaml", "hdl64e-semantickitti-geometry.yaml",
                            "hdl32e-semantickitti-thinned.yaml", "vlp16-semantickitti-thinned.yaml",
                            "os1-rellis.yaml"}) {
    const fs::path out = dir / model;
    const std::string shipped = std::string("config/models/") + model;
    terraind::config::ModelInfo ai, bi;
    const auto a = terraind::config::load_model_file(out, &ai);
    const auto b = terraind::config::load_model_file(src / shipped, &bi);
    ASSERT_EQ(a.num_features, b.num_features) << shipped;
    EXPECT_EQ(ai.scans, bi.scans) << shipped;
    EXPECT_EQ(ai.cells, bi.cells) << shipped;
    int differing = 0;
    auto same = [&](float x, float y, const std::string& what) {
      if (std::abs(x - y) <= 1e-3F * std::max(std::abs(x), std::abs(y)) + 1e-7F) return;
      if (++differing <= 5) ADD_FAILURE() << shipped << ": " << what << " retrained " << x << ", shipped " << y;
    };
    EXPECT_EQ(std::isnan(a.intensity_scan_mean), std::isnan(b.intensity_scan_mean)) << shipped;
    if (!std::isnan(a.intensity_scan_mean)) same(a.intensity_scan_mean, b.intensity_scan_mean, "intensity_scan_mean");
    const auto& ga = a.gaussians;
    const auto& gb = b.gaussians;
    for (std::size_t l = 1; l < 4; ++l) {
      ASSERT_EQ(ga.components[l], gb.components[l]) << shipped << " label " << l;
      for (std::size_t f = 0; f < static_cast<std::size_t>(a.num_features); ++f) {
        EXPECT_EQ(a.features[f], b.features[f]) << shipped;
        const std::string at = "label " + std::to_string(l) + " feature " + std::to_string(f);
        same(ga.mean[l][f], gb.mean[l][f], at + " mean");
        same(ga.stddev[l][f], gb.stddev[l][f], at + " stddev");
        same(ga.unmeasured[l][f], gb.unmeasured[l][f], at + " unmeasured share");
        for (std::size_t m = 0; m < static_cast<std::size_t>(ga.components[l]); ++m) {
          const auto &ca = ga.mixture[l][m], &cb = gb.mixture[l][m];
          const std::string cm = at + " component " + std::to_string(m);
          same(ca.mean[f], cb.mean[f], cm + " mean");
          same(ca.stddev[f], cb.stddev[f], cm + " stddev");
          if (f == 0) same(ca.weight, cb.weight, cm + " weight");
        }
      }
    }
    EXPECT_EQ(differing, 0) << shipped << ": parameters differing from the retrained model (retrain with "
                                           "tests/eval/train_shipped.sh)";
  }
  fs::remove_all(dir);
}

}  // namespace
