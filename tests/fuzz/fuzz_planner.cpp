// libFuzzer target for the planner with moving objects (pipeline/planner/planner.hpp): any
// input is a 20x20 m grid's labels (one byte per cell, as many as the input gives), then
// 45-byte records, each one moving object (position, velocity, orientation, size and the three
// standard deviations as raw floats: NaN, infinities, huge and negative numbers included; a
// cylinder flag from a byte), then a goal and a band. After the plan: the counts add up, a
// template taken has no Obstacle cell in its corridor and does not meet a moving object, and
// no plan is found where every template meets one. Built by tests/fuzz/CMakeLists.txt under
// -DTERRAIND_FUZZ=ON.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "terraind/pipeline/planner/planner.hpp"
#include "fuzz_util.hpp"

namespace pl = terraind::planner;

using terraind::fuzz::check;
using terraind::fuzz::f32;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const terraind::GridGeometry g = terraind::GridGeometry::from_size(20.0, 0.51282);
  static pl::Planner* planner = nullptr;  // one per process: its tables take a while
  static terraind::LabelGrid grid(g);
  if (planner == nullptr) {
    pl::PlannerParams p;
    p.moving.sigmas = 1.0;
    p.templates.templates_per_band = 7;
    p.templates.heading_bins = 12;
    planner = new pl::Planner(p, g);
  }
  const auto cells = static_cast<std::size_t>(g.num_cells());
  std::size_t at = 0;
  for (std::size_t i = 0; i < cells; ++i) {
    const std::uint8_t b = at < size ? data[at++] : 1;
    grid.labels[i] = static_cast<terraind::Terrain>(b % terraind::kNumTerrain);
  }
  std::vector<pl::MovingObstacle> moving;
  constexpr std::size_t kRecord = 45;
  while (size - at >= kRecord + 2) {
    const std::uint8_t* r = data + at;
    pl::MovingObstacle o;
    o.x_m = f32(r);
    o.y_m = f32(r + 4);
    o.vx_mps = f32(r + 8);
    o.vy_mps = f32(r + 12);
    o.yaw_rad = f32(r + 16);
    o.length_m = f32(r + 20);
    o.width_m = f32(r + 24);
    o.position_sigma_m = f32(r + 28);
    o.velocity_sigma_mps = f32(r + 32);
    o.accel_sigma_mps2 = f32(r + 36);
    o.cylinder = (r[44] & 1) != 0;
    moving.push_back(o);
    at += kRecord;
  }
  pl::PlanRequest req;
  const std::uint8_t gb = at < size ? data[at++] : 0;
  req.goal = (gb & 1) != 0 ? pl::Goal::heading((gb >> 1) * 3.0) : pl::Goal::point((gb >> 4) * 4.0 - 30.0, (gb & 14) * 2.0 - 14.0);
  req.current_band = at < size ? data[at++] % pl::kNumBands : 0;
  req.moving = moving;
  pl::PlanResult out;
  planner->plan(grid, req, out);

  check(out.moving_used + out.moving_ignored == static_cast<int>(moving.size()));
  check(out.moving_used <= pl::kMaxMovingObstacles);
  check(out.admissible >= 0 && out.moving_refused >= 0 && out.unseen_refused >= 0 &&
        out.admissible + out.moving_refused + out.unseen_refused <= planner->templates().size());
  // ok needs an admissible template; one may be admissible yet too costly for its band
  check(!out.ok || out.admissible > 0);
  if (out.ok) {
    check(std::isfinite(out.speed_mps) && std::isfinite(out.steering_deg) && std::isfinite(out.cost));
    check(planner->admissible(grid, out.template_index));
    check(!planner->meets_moving(out.template_index, moving));
  } else {
    check(out.mode == terraind::vehicle::DriveMode::Stop && out.speed_mps == 0.0);
  }
  return 0;
}
