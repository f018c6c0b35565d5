// Spline-template planner (thesis 4.7); the steps are listed in planner.hpp.
#include "terraind/pipeline/planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace terraind::planner {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Cost-to-go resolution: 1/100 of a street metre.
constexpr double kCostQuantum = 100.0;
/// Circles covering a box along its length, one per piece no longer than its width, 1 to
/// kMaxObstacleCircles; clamped as a double: a needle (width 1e-20 m) would need more than an
/// int holds.
int circles_along(double length_m, double width_m) {
  return static_cast<int>(
      std::clamp(std::ceil(length_m / width_m), 1.0, static_cast<double>(kMaxObstacleCircles)));
}
}

Planner::Planner(const PlannerParams& params, const GridGeometry& grid)
    : params_(params), grid_(grid), templates_(params.templates, grid) {
  if (!(params.cost_street > 0.0) || !(params.cost_rough > 0.0) || !(params.cost_unknown > 0.0)) {
    throw std::invalid_argument("planner: terrain costs must be positive");
  }
  if (!(params.max_unknown_share >= 0.0 && params.max_unknown_share <= 1.0)) {
    throw std::invalid_argument("planner: max_unknown_share must be in 0..1");
  }
  cell_cost_[static_cast<std::size_t>(Terrain::Unknown)] = params.cost_unknown;
  cell_cost_[static_cast<std::size_t>(Terrain::Street)] = params.cost_street;
  cell_cost_[static_cast<std::size_t>(Terrain::Rough)] = params.cost_rough;
  cell_cost_[static_cast<std::size_t>(Terrain::Obstacle)] = kInf;
  const auto n = static_cast<std::size_t>(grid.num_cells());
  ctg_.assign(n, kInf);
  blocked_.assign(n, 0);
  row_count_.assign(n, 0);
  // Dial's algorithm: quantised edge costs [diag][from][to]; entries are pushed once per
  // improvement, at most 8 per cell plus the seeds.
  std::uint32_t max_edge = 1;
  for (int d = 0; d < 2; ++d) {
    for (int a = 0; a < kNumTerrain; ++a) {
      for (int b = 0; b < kNumTerrain; ++b) {
        const double ca = cell_cost_[static_cast<std::size_t>(a)];
        const double cb = cell_cost_[static_cast<std::size_t>(b)];
        // a blocked seed (point goal inside an obstacle) leaves with its neighbour's cost
        const double c = std::isfinite(ca) ? 0.5 * (ca + cb) : cb;
        const double w = (d == 0 ? 1.0 : std::sqrt(2.0)) * grid.cell_m * c * kCostQuantum;
        const auto q = std::isfinite(w) ? static_cast<std::uint32_t>(std::max(1.0, std::round(w))) : 0U;
        edge_q_[static_cast<std::size_t>((d * kNumTerrain + a) * kNumTerrain + b)] = q;
        max_edge = std::max(max_edge, q);
      }
    }
  }
  std::size_t buckets = 1;
  while (buckets <= max_edge) buckets <<= 1;
  bucket_head_.assign(buckets, -1);
  dist_q_.assign(n, 0);
  entry_cell_.assign(9 * n + 4 * static_cast<std::size_t>(grid.cells), 0);
  entry_next_.assign(entry_cell_.size(), -1);
  seeds_.reserve(4 * static_cast<std::size_t>(grid.cells) + 1);
  candidates_.reserve(static_cast<std::size_t>(templates_.size()));

  const MovingParams& m = params.moving;
  if (!(m.horizon_s >= 0.0) || !(m.time_margin_s >= 0.0) || !(m.sigmas >= 0.0) || !(m.clearance_m >= 0.0) ||
      !(m.clearance_cost >= 0.0) ||
      !std::isfinite(m.horizon_s + m.time_margin_s + m.sigmas + m.clearance_m + m.clearance_cost)) {
    throw std::invalid_argument(
        "planner: moving-object horizon, time margin, sigmas, clearance and its cost must be >= 0");
  }
  // The robot's footprint, widened by d, covered by circles along its length.
  const RobotParams& rb = params.templates.robot;
  robot_circles_ = circles_along(rb.length_m, rb.width_m);
  const double piece = rb.length_m / robot_circles_;
  for (int i = 0; i < robot_circles_; ++i) {
    robot_offsets_[static_cast<std::size_t>(i)] = -0.5 * rb.length_m + piece * (i + 0.5);
  }
  robot_radius_ = std::hypot(0.5 * piece, 0.5 * rb.width_m) + rb.safety_distance_m;
  moving_.reserve(kMaxMovingObstacles);
  circles_.reserve(static_cast<std::size_t>(kMaxMovingObstacles) * kMaxObstacleCircles);
  near_.reserve(kMaxMovingObstacles);
}

int Planner::prepare_moving(std::span<const MovingObstacle> moving, int& ignored) {
  moving_.clear();
  circles_.clear();
  ignored = 0;
  if (!params_.moving.enabled) return 0;
  const double H = params_.moving.horizon_s;
  for (const MovingObstacle& o : moving) {
    const bool finite = std::isfinite(o.x_m + o.y_m + o.vx_mps + o.vy_mps + o.yaw_rad + o.length_m + o.width_m +
                                      o.position_sigma_m + o.velocity_sigma_mps + o.accel_sigma_mps2);
    // what no tracker of ground traffic reports: a box over 100 m, a speed over 100 m/s, a place
    // 10 km off, uncertainties beyond 1 km, 100 m/s or 100 m/s^2 (left out and counted, so that
    // one corrupted track cannot make every template meet it)
    const bool sized = o.length_m > 0.0 && (o.cylinder || o.width_m > 0.0) && o.length_m < 100.0 &&
                       o.width_m < 100.0 && std::hypot(o.vx_mps, o.vy_mps) <= 100.0 &&
                       std::abs(o.x_m) <= 1e4 && std::abs(o.y_m) <= 1e4 && o.position_sigma_m >= 0.0 &&
                       o.position_sigma_m <= 1e3 && o.velocity_sigma_mps >= 0.0 && o.velocity_sigma_mps <= 100.0 &&
                       o.accel_sigma_mps2 >= 0.0 && o.accel_sigma_mps2 <= 100.0;
    if (!finite || !sized || static_cast<int>(moving_.size()) == kMaxMovingObstacles) {
      ++ignored;
      continue;
    }
    MovingObject mo;
    mo.first = static_cast<int>(circles_.size());
    // a box: circles circumscribing equal pieces along its length; a cylinder: itself
    const int n = o.cylinder ? 1 : circles_along(o.length_m, o.width_m);
    const double piece = o.length_m / n;
    const double r = o.cylinder ? 0.5 * o.length_m : std::hypot(0.5 * piece, 0.5 * o.width_m);
    const double c = std::cos(o.yaw_rad);
    const double sn = std::sin(o.yaw_rad);
    double reach = 0.0;
    for (int i = 0; i < n; ++i) {
      const double a = o.cylinder ? 0.0 : -0.5 * o.length_m + piece * (i + 0.5);
      circles_.push_back({o.x_m + a * c, o.y_m + a * sn, r + robot_radius_});
      reach = std::max(reach, std::abs(a));
    }
    mo.count = n;
    // Behind the robot now and in its lane: a follower, whose speed along the robot's heading
    // decides whether it closes in (MovingObject::follower_speed).
    const double lane = 0.5 * params_.templates.robot.width_m + params_.templates.robot.safety_distance_m +
                        0.5 * (o.cylinder ? o.length_m : o.width_m);
    mo.follower_speed = o.x_m < 0.0 && std::abs(o.y_m) < lane ? o.vx_mps : -kInf;
    mo.p2 = o.position_sigma_m * o.position_sigma_m;
    mo.v2 = o.velocity_sigma_mps * o.velocity_sigma_mps;
    mo.a2 = o.accel_sigma_mps2 * o.accel_sigma_mps2;
    const double grow = params_.moving.sigmas * std::sqrt(mo.p2 + mo.v2 * H * H + 0.25 * mo.a2 * H * H * H * H);
    mo.x = o.x_m;
    mo.y = o.y_m;
    mo.vx = o.vx_mps;
    mo.vy = o.vy_mps;
    mo.extent = reach + r + robot_radius_ + std::abs(robot_offsets_[0]);
    mo.bx = o.x_m + 0.5 * H * o.vx_mps;
    mo.by = o.y_m + 0.5 * H * o.vy_mps;
    mo.br = 0.5 * H * std::hypot(o.vx_mps, o.vy_mps) + reach + r + robot_radius_ + grow;
    moving_.push_back(mo);
  }
  return static_cast<int>(moving_.size());
}

bool Planner::meets_moving(int t, std::span<const MovingObstacle> moving) {
  return moving_closeness(t, moving) < 0.0;
}

double Planner::moving_closeness(int t, std::span<const MovingObstacle> moving) {
  int ignored = 0;
  prepare_moving(moving, ignored);
  return moving_closeness(t, 0.0, 0.0, 0.0, 0.0);
}

double Planner::moving_closeness(int t, double ox, double oy, double oh, double t0_s) {
  const MovingParams& m = params_.moving;
  const SplineTemplate& tp = templates_.at(t);
  const double v = timing_speed(tp.band);
  if (moving_.empty() || t0_s - m.time_margin_s > m.horizon_s) return 0.0;
  const double clear = m.clearance_m;  // gaps beyond it are not measured
  // Every pose of a path of length L from A to B lies within L / 2 of the middle of AB.
  const Pose2 e = templates_.end_pose(t, oh);
  const double mx = ox + 0.5 * e.x_m;
  const double my = oy + 0.5 * e.y_m;
  const double rt = 0.5 * tp.length_m + std::abs(robot_offsets_[0]);
  near_.clear();
  for (std::size_t k = 0; k < moving_.size(); ++k) {
    const MovingObject& mo = moving_[k];
    if (mo.follower_speed > v) continue;  // closing in from behind: the follower's to avoid
    if (std::hypot(mo.bx - mx, mo.by - my) < rt + mo.br + clear) near_.push_back(static_cast<int>(k));
  }
  if (near_.empty()) return 0.0;
  double closeness = 0.0;  // summed over the poses
  const double c = std::cos(oh);
  const double sn = std::sin(oh);
  for (const PathPose& p : templates_.path_poses(t)) {
    const double time = t0_s + p.s_m / v;
    const double tau0 = std::max(0.0, time - m.time_margin_s);
    const double tau1 = std::min(m.horizon_s, time + m.time_margin_s);
    if (tau0 > tau1) break;  // later poses are later still
    const double px = ox + c * p.x_m - sn * p.y_m;
    const double py = oy + sn * p.x_m + c * p.y_m;
    const double h = oh + p.heading_rad;
    const double hc = std::cos(h);
    const double hs = std::sin(h);
    double gap = kInf;  // the smallest at this pose
    for (const int k : near_) {
      const MovingObject& mo = moving_[static_cast<std::size_t>(k)];
      const double grow =
          m.sigmas * std::sqrt(mo.p2 + mo.v2 * tau1 * tau1 + 0.25 * mo.a2 * tau1 * tau1 * tau1 * tau1);
      // what every circle of the object sweeps over [tau0, tau1]: the same segment, shifted
      const double dx = mo.vx * (tau1 - tau0);
      const double dy = mo.vy * (tau1 - tau0);
      const double len2 = dx * dx + dy * dy;
      {
        // the whole object against the whole robot first: its centre's segment over the window
        const double ax = mo.x + mo.vx * tau0 - px;
        const double ay = mo.y + mo.vy * tau0 - py;
        const double u = len2 > 0.0 ? std::clamp(-(ax * dx + ay * dy) / len2, 0.0, 1.0) : 0.0;
        const double wx = ax + u * dx;
        const double wy = ay + u * dy;
        const double reach = mo.extent + grow + clear;
        if (wx * wx + wy * wy >= reach * reach) continue;
      }
      for (int ci = mo.first; ci < mo.first + mo.count; ++ci) {
        const SweptCircle& sc = circles_[static_cast<std::size_t>(ci)];
        const double ax = sc.x + mo.vx * tau0;
        const double ay = sc.y + mo.vy * tau0;
        const double reach = sc.r + grow;
        for (int ri = 0; ri < robot_circles_; ++ri) {
          const double off = robot_offsets_[static_cast<std::size_t>(ri)];
          const double qx = px + off * hc - ax;
          const double qy = py + off * hs - ay;
          const double u = len2 > 0.0 ? std::clamp((qx * dx + qy * dy) / len2, 0.0, 1.0) : 0.0;
          const double wx = qx - u * dx;
          const double wy = qy - u * dy;
          const double d2 = wx * wx + wy * wy;
          if (d2 < reach * reach) return -1.0;  // met
          if (d2 < (reach + clear) * (reach + clear)) gap = std::min(gap, std::sqrt(d2) - reach);
        }
      }
    }
    if (gap < clear) closeness += 1.0 - gap / clear;
  }
  return closeness / static_cast<double>(templates_.path_poses(t).size());
}

int Planner::band_of_speed(double speed_mps) const {
  int best = 0;
  double best_d = kInf;
  for (int b = 0; b < kNumBands; ++b) {
    const double d = std::abs(params_.templates.bands[static_cast<std::size_t>(b)].speed_mps - speed_mps);
    if (d < best_d) {
      best_d = d;
      best = b;
    }
  }
  return best;
}

double Planner::outside_cost(double x_m, double y_m, const Goal& goal) const {
  // Beyond the grid nothing is known: cost_unknown per metre of straight line to the goal.
  if (goal.kind == Goal::Kind::Point) {
    return params_.cost_unknown * std::hypot(goal.x_m - x_m, goal.y_m - y_m);
  }
  const double h = goal.heading_deg * std::numbers::pi / 180.0;
  // progress along the heading; the constant keeps the value positive inside the grid
  return params_.cost_unknown * (2.0 * grid_.size_m() - (x_m * std::cos(h) + y_m * std::sin(h)));
}

double Planner::ctg_at(double x_m, double y_m, const Goal& goal) const {
  int ix = 0;
  int iy = 0;
  if (!grid_.cell_of(x_m, y_m, ix, iy)) return outside_cost(x_m, y_m, goal);
  const double v = ctg_[static_cast<std::size_t>(iy * grid_.cells + ix)];
  return std::isfinite(v) ? v : params_.unreachable_cost + outside_cost(x_m, y_m, goal);
}

void Planner::compute_cost_to_go(const LabelGrid& grid, const Goal& goal) {
  const int n = grid_.cells;
  const auto N = static_cast<std::size_t>(grid_.num_cells());
  // Grow obstacles by half the robot width (square structuring element, separable running
  // window), so the goal search does not thread the robot through gaps it cannot pass.
  const int k = static_cast<int>(std::floor(0.5 * params_.templates.robot.width_m / grid_.cell_m + 0.5));
  for (int iy = 0; iy < n; ++iy) {
    const Terrain* row = grid.labels.data() + static_cast<std::size_t>(iy) * static_cast<std::size_t>(n);
    std::uint16_t* out = row_count_.data() + static_cast<std::size_t>(iy) * static_cast<std::size_t>(n);
    int count = 0;
    for (int ix = -k; ix < n + k; ++ix) {
      const int add = ix + k;
      const int rem = ix - k - 1;
      if (add < n && row[add] == Terrain::Obstacle) ++count;
      if (rem >= 0 && rem < n && row[rem] == Terrain::Obstacle) --count;
      if (ix >= 0 && ix < n) out[ix] = static_cast<std::uint16_t>(count);
    }
  }
  for (int ix = 0; ix < n; ++ix) {
    int count = 0;
    for (int iy = -k; iy < n + k; ++iy) {
      const int add = iy + k;
      const int rem = iy - k - 1;
      if (add < n && row_count_[static_cast<std::size_t>(add * n + ix)] > 0) ++count;
      if (rem >= 0 && rem < n && row_count_[static_cast<std::size_t>(rem * n + ix)] > 0) --count;
      if (iy >= 0 && iy < n) blocked_[static_cast<std::size_t>(iy * n + ix)] = count > 0 ? 1 : 0;
    }
  }

  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::fill(dist_q_.begin(), dist_q_.end(), kNone);
  std::fill(bucket_head_.begin(), bucket_head_.end(), -1);
  seeds_.clear();
  int gx = 0;
  int gy = 0;
  // Costs are quantised relative to the cheapest seed: a goal thousands of km away costs more
  // than 2^32 quanta, though the seeds differ by a grid's width at most.
  double offset = 0.0;
  if (goal.kind == Goal::Kind::Point && grid_.cell_of(goal.x_m, goal.y_m, gx, gy)) {
    seeds_.emplace_back(0U, gy * n + gx);
  } else {
    // Heading, or a point beyond the grid: every free border cell, with the straight-line
    // cost from there to the goal.
    auto for_free_border = [&](auto&& f) {
      for (int i = 0; i < n; ++i) {
        const int border[4][2] = {{i, 0}, {i, n - 1}, {0, i}, {n - 1, i}};
        for (const auto& b : border) {
          const std::int32_t idx = b[1] * n + b[0];
          if (blocked_[static_cast<std::size_t>(idx)] != 0) continue;
          f(idx, outside_cost(grid_.center_m(b[0]), grid_.center_m(b[1]), goal));
        }
      }
    };
    offset = std::numeric_limits<double>::infinity();
    for_free_border([&](std::int32_t, double c) { offset = std::min(offset, c); });
    for_free_border([&](std::int32_t idx, double c) {
      seeds_.emplace_back(static_cast<std::uint32_t>(std::round((c - offset) * kCostQuantum)), idx);
    });
    std::sort(seeds_.begin(), seeds_.end());
  }
  const std::size_t mask = bucket_head_.size() - 1;
  std::size_t entries = 0;
  std::size_t queued = 0;
  auto push = [&](std::uint32_t q, std::int32_t cell) {
    if (entries == entry_cell_.size()) return;  // cannot happen (bound above); never grow
    const std::size_t b = q & mask;
    entry_cell_[entries] = cell;
    entry_next_[entries] = bucket_head_[b];
    bucket_head_[b] = static_cast<std::int32_t>(entries);
    ++entries;
    ++queued;
  };
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  std::size_t si = 0;
  std::uint32_t cur = seeds_.empty() ? 0 : seeds_.front().first;
  while (si < seeds_.size() || queued > 0) {
    // seeds join when the sweep reaches their cost (their spread exceeds the bucket ring)
    while (si < seeds_.size() && seeds_[si].first <= cur) {
      const auto [q, cell] = seeds_[si++];
      if (q < dist_q_[static_cast<std::size_t>(cell)]) {
        dist_q_[static_cast<std::size_t>(cell)] = q;
        push(q, cell);
      }
    }
    const std::size_t b = cur & mask;
    std::int32_t h = bucket_head_[b];
    bucket_head_[b] = -1;
    while (h >= 0) {
      const auto e = static_cast<std::size_t>(h);
      const std::int32_t i = entry_cell_[e];
      h = entry_next_[e];
      --queued;
      if (dist_q_[static_cast<std::size_t>(i)] != cur) continue;  // stale entry
      const int ix = i % n;
      const int iy = i / n;
      const auto li = static_cast<std::size_t>(grid.labels[static_cast<std::size_t>(i)]);
      for (int d = 0; d < 8; ++d) {
        const int jx = ix + kDx[d];
        const int jy = iy + kDy[d];
        if (jx < 0 || jy < 0 || jx >= n || jy >= n) continue;
        const std::int32_t j = jy * n + jx;
        if (blocked_[static_cast<std::size_t>(j)] != 0) continue;
        const auto lj = static_cast<std::size_t>(grid.labels[static_cast<std::size_t>(j)]);
        const std::uint32_t nq =
            cur + edge_q_[((d < 4 ? 0U : 1U) * kNumTerrain + li) * kNumTerrain + lj];
        if (nq < dist_q_[static_cast<std::size_t>(j)]) {
          dist_q_[static_cast<std::size_t>(j)] = nq;
          push(nq, j);
        }
      }
    }
    if (queued == 0 && si < seeds_.size()) {
      cur = seeds_[si].first;
    } else {
      ++cur;
    }
  }
  for (std::size_t i = 0; i < N; ++i) {
    ctg_[i] = dist_q_[i] == kNone ? kInf : offset + static_cast<double>(dist_q_[i]) / kCostQuantum;
  }
}

Planner::CorridorLook Planner::look_at(const LabelGrid& grid, int t) const {
  CorridorLook look;
  const auto cells = templates_.first_corridor(t);
  double sum = 0.0;
  std::size_t unknown = 0;
  for (const std::int32_t idx : cells) {
    const Terrain l = idx < 0 ? Terrain::Unknown : grid.labels[static_cast<std::size_t>(idx)];
    if (l == Terrain::Obstacle) {
      look.blocked = true;
      return look;
    }
    if (l == Terrain::Unknown) ++unknown;
    sum += cell_cost_[static_cast<std::size_t>(l)];
  }
  const auto n = static_cast<double>(cells.size());
  look.unseen = static_cast<double>(unknown) > params_.max_unknown_share * n;  // an empty corridor is not
  look.mean_cost = cells.empty() ? 0.0 : sum / n;
  return look;
}

bool Planner::admissible(const LabelGrid& grid, int t) const {
  const CorridorLook look = look_at(grid, t);
  return !look.blocked && !look.unseen;
}

void Planner::plan(const LabelGrid& grid, const PlanRequest& req, PlanResult& out) {
  out.ok = false;
  out.mode = vehicle::DriveMode::Stop;
  out.speed_mps = 0.0;
  out.steering_deg = req.last_steering_deg;
  out.curvature_1pm = 0.0;
  out.template_index = -1;
  out.chained_index = -1;
  out.band = -1;
  out.cost = 0.0;
  out.admissible = 0;
  out.moving_used = 0;
  out.moving_ignored = 0;
  out.moving_refused = 0;
  out.unseen_refused = 0;
  out.path_len = 0;
  if (grid.geometry.cells != grid_.cells || grid.labels.size() != ctg_.size()) return;
  out.moving_used = prepare_moving(req.moving, out.moving_ignored);

  compute_cost_to_go(grid, req.goal);

  const auto& lab = grid.labels;
  candidates_.clear();
  for (int t = 0; t < templates_.size(); ++t) {
    const SplineTemplate& tp = templates_.at(t);
    // one band faster per plan at most; slower, as far as it takes (slowing down is always
    // allowed: from the fastest band onto terrain only the slowest may drive, it slows, not stops)
    if (tp.band > req.current_band + 1) continue;
    const CorridorLook look = look_at(grid, t);
    if (look.blocked) continue;
    if (look.unseen) {
      ++out.unseen_refused;
      continue;
    }
    const double near = moving_closeness(t, 0.0, 0.0, 0.0, 0.0);
    if (near < 0.0) {
      ++out.moving_refused;
      continue;
    }
    ++out.admissible;
    const double mean = look.mean_cost;
    if (mean > params_.band_max_mean_cost[static_cast<std::size_t>(tp.band)]) continue;
    Candidate c;
    c.t = t;
    // mean cell cost times the length: a cost per metre of path that does not depend on how
    // many cells the raster happened to give this template
    c.terrain = mean * tp.length_m;
    c.extra = params_.smoothness_per_deg * std::abs(tp.steering_deg - req.last_steering_deg) +
              params_.band_penalty * (kNumBands - 1 - tp.band) + params_.moving.clearance_cost * near;
    c.score = c.terrain + c.extra + ctg_at(tp.end.x_m, tp.end.y_m, req.goal);
    candidates_.push_back(c);
  }
  if (candidates_.empty()) return;  // no admissible template: stop

  const auto k = std::min<std::size_t>(candidates_.size(),
                                       static_cast<std::size_t>(std::max(1, params_.chain_candidates)));
  std::partial_sort(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(k),
                    candidates_.end(),
                    [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
  const int n = grid_.cells;
  const int per_band = templates_.per_band();
  std::size_t best_i = 0;
  for (std::size_t ci = 0; ci < k; ++ci) {
    Candidate& c = candidates_[ci];
    const SplineTemplate& tp = templates_.at(c.t);
    int sx = 0;
    int sy = 0;
    if (!grid_.cell_of(tp.end.x_m, tp.end.y_m, sx, sy)) {
      c.total = c.score;  // ends beyond the grid: nothing to chain on
    } else {
      const int bin = templates_.heading_bin(tp.end.heading_rad);
      // the second template starts when the robot has driven the first
      const double t0 = tp.length_m / timing_speed(tp.band);
      double best2 = kInf;
      int best2_t = -1;
      for (int j = tp.band * per_band; j < (tp.band + 1) * per_band; ++j) {
        double sum = 0.0;
        bool blocked = false;
        for (const CellOffset o : templates_.chained_corridor(j, bin)) {
          const int ix = sx + o.dx;
          const int iy = sy + o.dy;
          Terrain l = Terrain::Unknown;
          if (ix >= 0 && iy >= 0 && ix < n && iy < n) l = lab[static_cast<std::size_t>(iy * n + ix)];
          if (l == Terrain::Obstacle) {
            blocked = true;
            break;
          }
          sum += cell_cost_[static_cast<std::size_t>(l)];
        }
        if (blocked) continue;
        const double near2 = moving_closeness(j, tp.end.x_m, tp.end.y_m, tp.end.heading_rad, t0);
        if (near2 < 0.0) continue;
        // the end point from the exact first end pose (the corridor used the binned one)
        const Pose2 e = templates_.end_pose(j, tp.end.heading_rad);
        const auto nc = templates_.chained_corridor(j, bin).size();
        const double mean2 = nc == 0 ? 0.0 : sum / static_cast<double>(nc);
        const double cost = mean2 * templates_.at(j).length_m + ctg_at(tp.end.x_m + e.x_m, tp.end.y_m + e.y_m, req.goal) +
                            0.5 * params_.smoothness_per_deg *
                                std::abs(templates_.at(j).steering_deg - tp.steering_deg) +
                            params_.moving.clearance_cost * near2;
        if (cost < best2) {
          best2 = cost;
          best2_t = j;
        }
      }
      if (best2_t >= 0) {
        c.total = c.terrain + c.extra + best2;
        c.chained = best2_t;
      } else {
        c.total = c.score + params_.dead_end_penalty;
      }
    }
    if (ci == 0 || c.total < candidates_[best_i].total) best_i = ci;
  }

  const Candidate& best = candidates_[best_i];
  const SplineTemplate& tp = templates_.at(best.t);
  out.ok = true;
  out.mode = vehicle::DriveMode::Drive;
  out.speed_mps = params_.templates.bands[static_cast<std::size_t>(tp.band)].speed_mps;
  out.steering_deg = tp.steering_deg;
  out.curvature_1pm = tp.curvature_1pm;
  out.template_index = best.t;
  out.chained_index = best.chained;
  out.band = tp.band;
  out.cost = best.total;
  // Path cells for drawing: the first template's centre line, then the chained one's.
  for (const std::int32_t idx : templates_.first_centerline(best.t)) {
    if (idx >= 0 && out.path_len < kMaxPathCells) out.path_cells[static_cast<std::size_t>(out.path_len++)] = idx;
  }
  if (best.chained >= 0) {
    int sx = 0;
    int sy = 0;
    (void)grid_.cell_of(tp.end.x_m, tp.end.y_m, sx, sy);
    const int bin = templates_.heading_bin(tp.end.heading_rad);
    for (const CellOffset o : templates_.chained_centerline(best.chained, bin)) {
      const int ix = sx + o.dx;
      const int iy = sy + o.dy;
      if (ix < 0 || iy < 0 || ix >= n || iy >= n || out.path_len >= kMaxPathCells) continue;
      out.path_cells[static_cast<std::size_t>(out.path_len++)] = iy * n + ix;
    }
  }
}

}  // namespace terraind::planner
