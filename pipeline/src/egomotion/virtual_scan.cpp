// Virtual scan (thesis 4.5 / 5.1.2 after [PT09]): polar grid, ground model per bearing, the
// nearest mid-height cell per bearing, its median reading.
#include "terraind/pipeline/egomotion/virtual_scan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace terraind::egomotion {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kTwoPi = 6.283185307179586;

/// Bearing in [0, 2 pi) of (x, y), not both 0. A rational approximation of atan on [0, 1]
/// (max error 1e-5 rad, a fraction of the 8.7e-3 rad of a 0.5 deg ray) folded over the
/// octants: std::atan2 costs more than the rest of the binning together.
float bearing(float x, float y) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float lo = std::min(ax, ay), hi = std::max(ax, ay);
  const float t = lo / hi;
  const float t2 = t * t;
  float a = t * (0.99997726F + t2 * (-0.33262347F + t2 * (0.19354346F + t2 * (-0.11643287F + t2 * (0.05265332F - t2 * 0.01172120F)))));
  if (ay > ax) a = 1.57079633F - a;
  if (x < 0.0F) a = 3.14159265F - a;
  if (y < 0.0F) a = 6.28318531F - a;
  return a;
}

}  // namespace

VirtualScanBuilder::VirtualScanBuilder(const VirtualScanConfig& config, std::size_t max_points)
    : config_(config), max_points_(max_points) {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("virtual scan: ") + what);
  };
  need(config.rays >= 8 && config.rays <= 16384, "rays must be 8 ... 16384");
  need(config.range_bin_m > 0.0, "range_bin_m must be > 0");
  need(config.min_range_m >= 0.0 && config.max_range_m > config.min_range_m,
       "max_range_m must exceed min_range_m (>= 0)");
  need(config.max_range_m / config.range_bin_m <= 100000.0, "max_range_m / range_bin_m is too many bins");
  need(config.min_height_m < config.max_height_m, "min_height_m must be below max_height_m");
  need(config.ground_slope >= 0.0 && config.ground_step_m >= 0.0, "ground_slope and ground_step_m must be >= 0");
  bins_ = static_cast<int>(std::ceil(config.max_range_m / config.range_bin_m));
  const auto cells = static_cast<std::size_t>(config.rays) * static_cast<std::size_t>(bins_);
  cell_min_z_.assign(cells, kInf);
  cell_ground_z_.assign(cells, 0.0F);
  point_cell_.assign(max_points, -1);
  point_ray_.assign(max_points, 0);
  const auto rays = static_cast<std::size_t>(config.rays);
  best_bin_.assign(rays, 0);
  ray_count_.assign(rays, 0);
  ray_offset_.assign(rays + 1, 0);
  members_.assign(max_points, 0);
  scan_.range_m.assign(rays, 0.0F);
  scan_.ground_z_m.assign(rays, 0.0F);
  scan_.points_x_m.assign(rays, 0.0F);
  scan_.points_y_m.assign(rays, 0.0F);
}

double VirtualScanBuilder::bearing_rad(int ray) const {
  return (static_cast<double>(ray) + 0.5) * kTwoPi / static_cast<double>(config_.rays);
}

const VirtualScan& VirtualScanBuilder::build(std::span<const Point> points) {
  const std::size_t n = std::min(points.size(), max_points_);
  dropped_ = points.size() - n;
  const int rays = config_.rays;
  const auto min_r2 = static_cast<float>(config_.min_range_m * config_.min_range_m);
  const auto max_r = static_cast<float>(config_.max_range_m);
  const auto inv_bin = static_cast<float>(1.0 / config_.range_bin_m);
  const auto rays_per_rad = static_cast<float>(static_cast<double>(rays) / kTwoPi);
  std::fill(cell_min_z_.begin(), cell_min_z_.end(), kInf);

  // 1. Polar grid: each reading's cell, each cell's lowest reading.
  for (std::size_t i = 0; i < n; ++i) {
    const Point& p = points[i];
    const float r2 = p.x_m * p.x_m + p.y_m * p.y_m;
    const float r = std::sqrt(r2);
    // r < max_r bounds x and y; a corrupt z (1e38 m) is left out as beyond kMaxReturnRangeM;
    // a point on the axis (r = 0, the self-filter's zeroed returns) has no bearing
    if (!(r2 >= min_r2) || !(r2 > 0.0F) || !(r < max_r) || !(std::abs(p.z_m) <= kMaxReturnRangeM)) {
      point_cell_[i] = -1;
      continue;
    }
    const float a = bearing(p.x_m, p.y_m);
    const int ray = std::clamp(static_cast<int>(a * rays_per_rad), 0, rays - 1);
    const int bin = std::min(static_cast<int>(r * inv_bin), bins_ - 1);
    const int c = ray * bins_ + bin;
    point_cell_[i] = c;
    point_ray_[i] = static_cast<std::uint16_t>(ray);
    float& m = cell_min_z_[static_cast<std::size_t>(c)];
    m = std::min(m, p.z_m);
  }

  // 2. Ground model per bearing, outwards from under the sensor: a cell whose lowest reading
  // rises from the last ground cell by less than the slope limit continues the ground (so
  // does any descent); a higher one, or an empty cell, keeps the last ground height.
  for (int ray = 0; ray < rays; ++ray) {
    auto ground = static_cast<float>(-config_.sensor_height_m);
    float last_r = 0.0F;
    for (int bin = 0; bin < bins_; ++bin) {
      const auto c = static_cast<std::size_t>(ray * bins_ + bin);
      const float z = cell_min_z_[c];
      const float r = (static_cast<float>(bin) + 0.5F) * static_cast<float>(config_.range_bin_m);
      if (z < kInf &&
          z - ground <= static_cast<float>(config_.ground_slope) * (r - last_r) + static_cast<float>(config_.ground_step_m)) {
        ground = z;
        last_r = r;
      }
      cell_ground_z_[c] = ground;
    }
  }

  // 3. Per bearing the nearest cell holding a reading in the height band above its ground.
  // Readings outside the band are done with: their cell is cleared, so that from here on
  // point_cell_ >= 0 means "in the band". (Ray and bin kept per point: integer division in
  // these passes costs more than the rest.)
  std::fill(best_bin_.begin(), best_bin_.end(), bins_);
  const auto lo = static_cast<float>(config_.min_height_m), hi = static_cast<float>(config_.max_height_m);
  for (std::size_t i = 0; i < n; ++i) {
    const int c = point_cell_[i];
    if (c < 0) continue;
    const float h = points[i].z_m - cell_ground_z_[static_cast<std::size_t>(c)];
    if (!(h >= lo && h <= hi)) {
      point_cell_[i] = -1;
      continue;
    }
    const int ray = point_ray_[i];
    auto& b = best_bin_[static_cast<std::size_t>(ray)];
    b = std::min(b, c - ray * bins_);
  }

  // 4. The median reading of each such cell (counting sort of the members by ray).
  std::fill(ray_count_.begin(), ray_count_.end(), 0U);
  auto member = [&](std::size_t i) {
    const int c = point_cell_[i];
    if (c < 0) return false;
    const int ray = point_ray_[i];
    return c - ray * bins_ == best_bin_[static_cast<std::size_t>(ray)];
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (member(i)) ++ray_count_[point_ray_[i]];
  }
  ray_offset_[0] = 0;
  for (std::size_t r = 0; r < static_cast<std::size_t>(rays); ++r) ray_offset_[r + 1] = ray_offset_[r] + ray_count_[r];
  std::fill(ray_count_.begin(), ray_count_.end(), 0U);
  for (std::size_t i = 0; i < n; ++i) {
    if (!member(i)) continue;
    const std::size_t r = point_ray_[i];
    members_[ray_offset_[r] + ray_count_[r]++] = static_cast<std::uint32_t>(i);
  }
  auto range_of = [&](std::uint32_t i) {
    const Point& p = points[i];
    return p.x_m * p.x_m + p.y_m * p.y_m;
  };
  scan_.valid = 0;
  for (std::size_t r = 0; r < static_cast<std::size_t>(rays); ++r) {
    const std::uint32_t b = ray_offset_[r], e = ray_offset_[r + 1];
    if (b == e) {
      scan_.range_m[r] = 0.0F;
      continue;
    }
    auto* first = members_.data() + b;
    auto* mid = first + (e - b) / 2;
    std::nth_element(first, mid, members_.data() + e,
                     [&](std::uint32_t u, std::uint32_t v) { return range_of(u) < range_of(v); });
    const Point& p = points[*mid];
    scan_.range_m[r] = std::sqrt(range_of(*mid));
    scan_.ground_z_m[r] = cell_ground_z_[static_cast<std::size_t>(static_cast<int>(r) * bins_ + best_bin_[r])];
    scan_.points_x_m[scan_.valid] = p.x_m;
    scan_.points_y_m[scan_.valid] = p.y_m;
    ++scan_.valid;
  }
  return scan_;
}

}  // namespace terraind::egomotion
