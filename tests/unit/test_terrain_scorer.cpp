// `terraind classify` on real labelled scans, then `terraind eval` and the independent scorer
// (../shared/tools/score_terrain.py) on the same scans: both must give the same figures.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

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

void agree(const std::string& config, const std::string& model, const std::string& label_map,
           const std::string& dataset, const std::vector<std::pair<fs::path, fs::path>>& scans) {
  const fs::path dir = fs::temp_directory_path() / ("terraind_scorer_" + dataset);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = TERRAIND_BINARY;
  const fs::path src = terraind::test::source_dir();
  std::string score_args, eval_args;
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
    eval_args.append(" --scan ").append(scan.string()).append(" --labels ").append(label.string());
    ++i;
  }
  int st = 0;
  const std::string scored = run(python() + " " + (terraind::test::data_dir() / "../tools/score_terrain.py").string() +
                                     " --dataset " + dataset + score_args, st);
  ASSERT_EQ(st, 0) << scored;
  const auto pos = scored.find("RESULT ");
  ASSERT_NE(pos, std::string::npos) << scored;
  const auto ref = numbers(scored.substr(pos));
  const fs::path json = dir / "eval.json";
  const std::string printed = run(bin + " eval --config " + (src / config).string() + " --model " +
                                      (src / model).string() + " --label-map " + (src / label_map).string() +
                                      eval_args + " --json " + json.string(), st);
  ASSERT_EQ(st, 0) << printed;
  std::ifstream in(json);
  std::stringstream ss;
  ss << in.rdbuf();
  const auto mine = numbers(ss.str());
  ASSERT_EQ(ref.size(), 9U) << scored;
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

// `terraind train --dump`: one row per labelled cell, with its features, its centre and
// whether the grown ground surface reached it (the data behind the error analyses of
// docs/terrain.md).
TEST(TerrainTrainDump, RowsNameTheirCellAndWhetherTheGroundReachedIt) {
  const fs::path dir = fs::temp_directory_path() / "terraind_train_dump";
  fs::remove_all(dir);
  fs::create_directories(dir);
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

}  // namespace
