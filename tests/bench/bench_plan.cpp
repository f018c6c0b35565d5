// BM_Plan_<Case>: one plan (cost-to-go Dijkstra + first-level templates + chaining) on a
// 100x100 m grid (195x195 cells) with the full template set (3 bands x 31 templates, 36 chain
// headings), as in DESIGN.md "Benchmarks". The thesis reports 1.1-2.4 ms (Table 4.8).
// BM_Plan_Traffic: the open street with a full table of moving objects (64: cars in both
// lanes, cars crossing, pedestrians) that the templates must keep clear of; BM_Plan_OpenStreet
// in the same run is its baseline.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "terraind/pipeline/planner/planner.hpp"
#include "tools/planner_scenes.hpp"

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

/// kMaxMovingObstacles objects around the robot, all within the horizon's reach, most of them
/// passing beside its way (so every pair is tested), a few crossing it.
std::vector<planner::MovingObstacle> traffic() {
  std::vector<planner::MovingObstacle> v;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> along(-40.0, 40.0), ahead(25.0, 45.0), side(8.0, 20.0), speed(5.0, 15.0);
  auto car = [&](double x, double y, double vx, double vy) {
    planner::MovingObstacle o = test::moving_car(x, y, vx, vy);
    o.position_sigma_m = 0.3;
    o.velocity_sigma_mps = 0.3;
    v.push_back(o);
  };
  for (int i = 0; i < 16; ++i) car(along(rng), 6.0, speed(rng), 0.0);     // the next lanes, both ways
  for (int i = 0; i < 16; ++i) car(along(rng), -6.0, -speed(rng), 0.0);
  for (int i = 0; i < 16; ++i) car(ahead(rng), -30.0 - 10.0 * i, 0.0, speed(rng));  // crossing ahead
  for (int i = 0; i < 16; ++i) {
    planner::MovingObstacle o;
    o.x_m = along(rng) / 2.0;
    o.y_m = (i % 2 == 0 ? 1.0 : -1.0) * side(rng);
    o.vx_mps = 1.2;
    o.length_m = o.width_m = 0.6;
    o.cylinder = true;
    o.position_sigma_m = 0.2;
    o.velocity_sigma_mps = 0.2;
    o.accel_sigma_mps2 = 0.5;
    v.push_back(o);
  }
  return v;
}

void run(benchmark::State& state, const LabelGrid& grid, planner::Goal goal,
         const std::vector<planner::MovingObstacle>& moving = {}) {
  planner::PlannerParams params;
  params.moving.sigmas = 1.0;  // the most reach: the most pairs to test
  planner::Planner p(params, grid.geometry);
  planner::PlanResult r;
  planner::PlanRequest req;
  req.goal = goal;
  req.current_band = 1;
  req.moving = moving;
  for (auto _ : state) {
    p.plan(grid, req, r);
    benchmark::DoNotOptimize(r.steering_deg);
  }
  state.counters["admissible"] = r.admissible;
  state.counters["band"] = r.band;
  state.counters["ok"] = r.ok ? 1 : 0;
  state.counters["moving"] = r.moving_used;
  state.counters["moving_refused"] = r.moving_refused;
}

}  // namespace

static void BM_Plan_OpenStreet(benchmark::State& s) { run(s, open_street(), planner::Goal::heading(0)); }
static void BM_Plan_Wall(benchmark::State& s) { run(s, wall(), planner::Goal::heading(0)); }
static void BM_Plan_Cluttered(benchmark::State& s) { run(s, cluttered(), planner::Goal::point(40, -20)); }
static void BM_Plan_Traffic(benchmark::State& s) { run(s, open_street(), planner::Goal::heading(0), traffic()); }
BENCHMARK(BM_Plan_OpenStreet)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan_Traffic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan_Wall)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Plan_Cluttered)->Unit(benchmark::kMillisecond);
