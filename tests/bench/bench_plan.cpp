// BM_Plan_<Case>: one plan (cost-to-go Dijkstra + first-level templates + chaining) on a
// 100x100 m grid (195x195 cells) with the full template set (3 bands x 31 templates, 36 chain
// headings), as in DESIGN.md "Benchmarks". The thesis reports 1.1-2.4 ms (Table 4.8).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "terraind/pipeline/planner/planner.hpp"

using namespace terraind;

namespace {

GridGeometry geometry() { return GridGeometry::from_size(100.0, 0.51282); }

void fill_rect(LabelGrid& g, double x0, double x1, double y0, double y1, Terrain t) {
  for (int iy = 0; iy < g.geometry.cells; ++iy) {
    for (int ix = 0; ix < g.geometry.cells; ++ix) {
      const double x = g.geometry.center_m(ix);
      const double y = g.geometry.center_m(iy);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) g.at(ix, iy) = t;
    }
  }
}

LabelGrid open_street() {
  LabelGrid g(geometry());
  std::fill(g.labels.begin(), g.labels.end(), Terrain::Rough);
  fill_rect(g, -50, 50, -4, 4, Terrain::Street);  // a road through fields
  return g;
}

LabelGrid wall() {
  LabelGrid g = open_street();
  fill_rect(g, 10, 11, -50, 3, Terrain::Obstacle);
  return g;
}

/// Street with random obstacles (1 % of the cells) and Rough / Unknown patches.
LabelGrid cluttered() {
  LabelGrid g(geometry());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& c : g.labels) {
    const double r = u(rng);
    c = r < 0.01 ? Terrain::Obstacle : (r < 0.25 ? Terrain::Rough : (r < 0.35 ? Terrain::Unknown : Terrain::Street));
  }
  fill_rect(g, -3, 3, -3, 3, Terrain::Street);  // the robot stands somewhere
  return g;
}

void run(benchmark::State& state, const LabelGrid& grid, planner::Goal goal) {
  planner::Planner p({}, grid.geometry);
  planner::PlanResult r;
  planner::PlanRequest req;
  req.goal = goal;
  req.current_band = 1;
  for (auto _ : state) {
    p.plan(grid, req, r);
    benchmark::DoNotOptimize(r.steering_deg);
  }
  state.counters["admissible"] = r.admissible;
  state.counters["band"] = r.band;
  state.counters["ok"] = r.ok ? 1 : 0;
}

}  // namespace

static void BM_Plan_OpenStreet(benchmark::State& s) { run(s, open_street(), planner::Goal::heading(0)); }
static void BM_Plan_Wall(benchmark::State& s) { run(s, wall(), planner::Goal::heading(0)); }
static void BM_Plan_Cluttered(benchmark::State& s) { run(s, cluttered(), planner::Goal::point(40, -20)); }
BENCHMARK(BM_Plan_OpenStreet)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan_Wall)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan_Cluttered)->Unit(benchmark::kMillisecond);
