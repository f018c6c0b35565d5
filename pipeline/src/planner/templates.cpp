// Spline template generation and corridor rasterisation (thesis 4.7, Figure 4.13). Start-up
// only: allocation here is fine; the planner reads the finished tables.
#include "terraind/pipeline/planner/templates.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace terraind::planner {

namespace {

constexpr double kPi = std::numbers::pi;

double wrap_pi(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a < -kPi) a += 2.0 * kPi;
  return a;
}

/// Centre line of one template: clothoid ramp then arc, integrated with the midpoint rule,
/// extended straight by half the robot length so the corridor covers the front of the robot
/// at the end pose.
std::vector<Pose2> integrate(double kappa, double length_m, double ramp_m, double step_m,
                             double front_m) {
  std::vector<Pose2> out;
  Pose2 p;
  out.push_back(p);
  const int n = std::max(1, static_cast<int>(std::ceil(length_m / step_m)));
  const double ds = length_m / n;
  for (int i = 0; i < n; ++i) {
    const double s_mid = (i + 0.5) * ds;
    const double k = ramp_m > 0.0 ? kappa * std::min(1.0, s_mid / ramp_m) : kappa;
    const double th_mid = p.heading_rad + 0.5 * k * ds;
    p.x_m += ds * std::cos(th_mid);
    p.y_m += ds * std::sin(th_mid);
    p.heading_rad += k * ds;
    out.push_back(p);
  }
  const int m = static_cast<int>(std::ceil(front_m / step_m));
  const Pose2 end = p;
  for (int i = 1; i <= m; ++i) {
    Pose2 q = end;
    const double s = std::min(front_m, i * step_m);
    q.x_m += s * std::cos(end.heading_rad);
    q.y_m += s * std::sin(end.heading_rad);
    out.push_back(q);
  }
  return out;
}

/// Cells (offsets from the start cell) whose square lies within `r` of any sample, the start
/// point sitting at (fx, fy) cells inside the start cell, the samples rotated by `rot`.
/// `center_only` gives the cells the centre line itself passes through (for drawing).
std::vector<CellOffset> rasterize(const std::vector<Pose2>& samples, std::size_t n_path,
                                  double rot, double fx, double fy, double cell, double r,
                                  bool center_only) {
  const double c = std::cos(rot);
  const double s = std::sin(rot);
  const std::size_t n = center_only ? n_path : samples.size();
  std::vector<double> px(n);
  std::vector<double> py(n);
  double minx = 1e9, maxx = -1e9, miny = 1e9, maxy = -1e9;
  for (std::size_t i = 0; i < n; ++i) {
    // sample in cell units, relative to the start cell's minimum corner
    px[i] = (c * samples[i].x_m - s * samples[i].y_m) / cell + fx;
    py[i] = (s * samples[i].x_m + c * samples[i].y_m) / cell + fy;
    minx = std::min(minx, px[i]);
    maxx = std::max(maxx, px[i]);
    miny = std::min(miny, py[i]);
    maxy = std::max(maxy, py[i]);
  }
  std::vector<CellOffset> out;
  if (center_only) {
    for (std::size_t i = 0; i < n; ++i) {
      const CellOffset o{static_cast<std::int16_t>(std::floor(px[i])),
                         static_cast<std::int16_t>(std::floor(py[i]))};
      if (out.empty() || out.back().dx != o.dx || out.back().dy != o.dy) out.push_back(o);
    }
    return out;
  }
  const double rc = r / cell;
  const int bx0 = static_cast<int>(std::floor(minx - rc)) - 1;
  const int by0 = static_cast<int>(std::floor(miny - rc)) - 1;
  const int bw = static_cast<int>(std::floor(maxx + rc)) + 2 - bx0;
  const int bh = static_cast<int>(std::floor(maxy + rc)) + 2 - by0;
  std::vector<std::uint8_t> mark(static_cast<std::size_t>(bw) * static_cast<std::size_t>(bh), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int x0 = static_cast<int>(std::floor(px[i] - rc));
    const int x1 = static_cast<int>(std::floor(px[i] + rc));
    const int y0 = static_cast<int>(std::floor(py[i] - rc));
    const int y1 = static_cast<int>(std::floor(py[i] + rc));
    for (int iy = y0; iy <= y1; ++iy) {
      const double ddy = std::max(0.0, std::max(iy - py[i], py[i] - (iy + 1)));
      for (int ix = x0; ix <= x1; ++ix) {
        // distance from the sample to the cell square [ix, ix+1] x [iy, iy+1]; a square that
        // only touches the corridor's edge is not covered
        const double ddx = std::max(0.0, std::max(ix - px[i], px[i] - (ix + 1)));
        if (ddx * ddx + ddy * ddy < rc * rc - 1e-9) {
          mark[static_cast<std::size_t>((iy - by0) * bw + (ix - bx0))] = 1;
        }
      }
    }
  }
  for (int iy = 0; iy < bh; ++iy) {
    for (int ix = 0; ix < bw; ++ix) {
      if (mark[static_cast<std::size_t>(iy * bw + ix)] != 0) {
        out.push_back({static_cast<std::int16_t>(ix + bx0), static_cast<std::int16_t>(iy + by0)});
      }
    }
  }
  return out;
}

}  // namespace

TemplateSet::TemplateSet(const TemplateParams& params, const GridGeometry& grid)
    : params_(params), grid_(grid) {
  const RobotParams& rb = params.robot;
  if (params.templates_per_band < 1 || params.heading_bins < 4 || rb.wheelbase_m <= 0.0 ||
      rb.max_steering_deg <= 0.0 || rb.max_steering_deg >= 89.0 || params.sample_step_m <= 0.0 ||
      !(params.pose_step_m > 0.0)) {
    throw std::invalid_argument("planner: invalid template parameters");
  }
  half_width_m_ = 0.5 * rb.width_m + rb.safety_distance_m;
  const double kappa_steer = std::tan(rb.max_steering_deg * kPi / 180.0) / rb.wheelbase_m;
  const int n = params.templates_per_band;
  // Sensor position inside its cell, in cells (0.5 for an odd number of cells).
  const double f0 = -grid.origin_m() / grid.cell_m;
  const double fx0 = f0 - std::floor(f0);
  const int c0 = static_cast<int>(std::floor(f0));
  for (int b = 0; b < kNumBands; ++b) {
    const SpeedBand& band = params.bands[static_cast<std::size_t>(b)];
    const double v = std::max(band.speed_mps, 0.1);
    const double kappa_max = std::min(kappa_steer, params.max_lateral_accel_mps2 / (v * v));
    for (int i = 0; i < n; ++i) {
      // Spread finer near straight ahead, where most driving happens: kappa ~ u |u|^0.5.
      const double u = n == 1 ? 0.0 : -1.0 + 2.0 * i / (n - 1);
      const double kappa = kappa_max * u * std::sqrt(std::abs(u));
      SplineTemplate t;
      t.band = b;
      t.index_in_band = i;
      t.curvature_1pm = kappa;
      t.steering_deg = std::atan(rb.wheelbase_m * kappa) * 180.0 / kPi;
      t.length_m = band.length_m;
      auto samples = integrate(kappa, band.length_m, params.ramp_fraction * band.length_m,
                               params.sample_step_m, 0.5 * rb.length_m);
      const std::size_t n_path =
          static_cast<std::size_t>(std::max(1, static_cast<int>(std::ceil(band.length_m / params.sample_step_m)))) + 1;
      t.end = samples[n_path - 1];
      templates_.push_back(t);
      {
        // every k-th centre-line sample, and the end
        const auto k = static_cast<std::size_t>(
            std::max(1L, std::lround(params.pose_step_m / params.sample_step_m)));
        Range rg{static_cast<std::uint32_t>(poses_.size()), 0};
        const double ds = band.length_m / static_cast<double>(n_path - 1);
        for (std::size_t j = 0; j < n_path; j += k) {
          poses_.push_back({static_cast<float>(samples[j].x_m), static_cast<float>(samples[j].y_m),
                            static_cast<float>(samples[j].heading_rad), static_cast<float>(ds * static_cast<double>(j))});
        }
        if ((n_path - 1) % k != 0) {
          poses_.push_back({static_cast<float>(t.end.x_m), static_cast<float>(t.end.y_m),
                            static_cast<float>(t.end.heading_rad), static_cast<float>(band.length_m)});
        }
        rg.count = static_cast<std::uint32_t>(poses_.size() - rg.begin);
        pose_ranges_.push_back(rg);
      }

      auto add_first = [&](bool center, std::vector<Range>& ranges) {
        const auto cells = rasterize(samples, n_path, 0.0, fx0, fx0, grid.cell_m, half_width_m_, center);
        Range rg{static_cast<std::uint32_t>(first_cells_.size()), static_cast<std::uint32_t>(cells.size())};
        for (const CellOffset& o : cells) {
          const int ix = c0 + o.dx;
          const int iy = c0 + o.dy;
          // Beside the robot the test is the corridor's own: a cell whose square reaches into
          // the widened footprint (not only one whose centre lies in it).
          if (!center && params.skip_start_footprint &&
              std::abs(grid.center_m(ix)) <= 0.5 * rb.length_m &&
              std::abs(grid.center_m(iy)) - 0.5 * grid.cell_m < half_width_m_) {
            continue;  // under the robot now (see TemplateParams::skip_start_footprint)
          }
          const bool inside = ix >= 0 && iy >= 0 && ix < grid.cells && iy < grid.cells;
          first_cells_.push_back(inside ? iy * grid.cells + ix : -1);
        }
        rg.count = static_cast<std::uint32_t>(first_cells_.size() - rg.begin);
        ranges.push_back(rg);
      };
      add_first(false, first_corridor_);
      add_first(true, first_center_);
      for (int bin = 0; bin < params.heading_bins; ++bin) {
        const double rot = bin_heading_rad(bin);
        for (bool center : {false, true}) {
          const auto cells = rasterize(samples, n_path, rot, 0.5, 0.5, grid.cell_m, half_width_m_, center);
          Range rg{static_cast<std::uint32_t>(chained_cells_.size()), static_cast<std::uint32_t>(cells.size())};
          chained_cells_.insert(chained_cells_.end(), cells.begin(), cells.end());
          (center ? chained_center_ : chained_corridor_).push_back(rg);
        }
      }
    }
  }
}

int TemplateSet::heading_bin(double heading_rad) const {
  const double step = 2.0 * kPi / params_.heading_bins;
  const long b = std::lround(wrap_pi(heading_rad) / step);
  const long nb = params_.heading_bins;
  return static_cast<int>(((b % nb) + nb) % nb);
}

double TemplateSet::bin_heading_rad(int bin) const {
  return wrap_pi(2.0 * kPi * bin / params_.heading_bins);
}

std::span<const std::int32_t> TemplateSet::first_corridor(int t) const {
  const Range r = first_corridor_[static_cast<std::size_t>(t)];
  return {first_cells_.data() + r.begin, r.count};
}
std::span<const std::int32_t> TemplateSet::first_centerline(int t) const {
  const Range r = first_center_[static_cast<std::size_t>(t)];
  return {first_cells_.data() + r.begin, r.count};
}
std::span<const CellOffset> TemplateSet::chained_corridor(int t, int bin) const {
  const Range r = chained_corridor_[static_cast<std::size_t>(t * params_.heading_bins + bin)];
  return {chained_cells_.data() + r.begin, r.count};
}
std::span<const CellOffset> TemplateSet::chained_centerline(int t, int bin) const {
  const Range r = chained_center_[static_cast<std::size_t>(t * params_.heading_bins + bin)];
  return {chained_cells_.data() + r.begin, r.count};
}

std::span<const PathPose> TemplateSet::path_poses(int t) const {
  const Range r = pose_ranges_[static_cast<std::size_t>(t)];
  return {poses_.data() + r.begin, r.count};
}

Pose2 TemplateSet::end_pose(int t, double heading_rad) const {
  const Pose2& e = templates_[static_cast<std::size_t>(t)].end;
  const double c = std::cos(heading_rad);
  const double s = std::sin(heading_rad);
  return {c * e.x_m - s * e.y_m, s * e.x_m + c * e.y_m, wrap_pi(heading_rad + e.heading_rad)};
}

}  // namespace terraind::planner
