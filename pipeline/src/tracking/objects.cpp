#include "terraind/pipeline/tracking/objects.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::tracking {

const char* to_string(ObjectClass c) {
  switch (c) {
    case ObjectClass::Vehicle: return "vehicle";
    case ObjectClass::Pedestrian: return "pedestrian";
    case ObjectClass::Other: break;
  }
  return "other";
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("tracking.objects: " + what);
}
}  // namespace

ObjectExtractor::ObjectExtractor(const GridGeometry& geometry, const ObjectConfig& config,
                                 std::size_t max_points)
    : geometry_(geometry), config_(config), max_points_(max_points) {
  require(geometry.cells > 0 && geometry.cell_m > 0.0, "the grid has no cells");
  require(std::isfinite(config.min_height_m) && std::isfinite(config.max_height_m) &&
              config.min_height_m >= 0.0 && config.max_height_m > config.min_height_m,
          "min_height_m must be >= 0 and below max_height_m");
  require(config.min_points >= 1, "min_points must be >= 1");
  require(std::isfinite(config.max_extent_m) && config.max_extent_m > 0.0, "max_extent_m must be > 0");
  require(config.pedestrian_max_size_m > 0.0 && config.vehicle_max_length_m > config.pedestrian_max_size_m,
          "vehicle_max_length_m must exceed pedestrian_max_size_m > 0");
  require(config.pedestrian_max_top_m >= config.pedestrian_min_top_m, "pedestrian_max_top_m below pedestrian_min_top_m");
  require(config.vehicle_max_width_m > 0.0, "vehicle_max_width_m must be > 0");
  require(config.fit_angles >= 2 && config.fit_angles <= 360, "fit_angles must be 2..360");
  require(config.fit_max_points >= 4, "fit_max_points must be >= 4");
  require(config.max_detections >= 1, "max_detections must be >= 1");
  const auto cells = static_cast<std::size_t>(geometry.num_cells());
  object_cells_.assign(cells, 0);
  top_.assign(cells, 0.0F);
  component_.assign(cells, -1);
  queue_.assign(cells, 0);
  cluster_points_.assign(cells, 0);
  cluster_start_.assign(cells + 1, 0);
  cluster_fill_.assign(cells, 0);
  cluster_ok_.assign(cells, 0);
  cluster_top_.assign(cells, 0.0F);
  cluster_box_.assign(cells, {0, 0, -1, -1});
  xy_.assign(2 * max_points, 0.0F);
  object_points_.assign(max_points, 0);
  fit_xy_.assign(2 * static_cast<std::size_t>(config.fit_max_points), 0.0F);
  detections_.resize(static_cast<std::size_t>(config.max_detections));
}

void ObjectExtractor::fit_box(std::span<const float> xy, Detection& d) const {
  const std::size_t n = xy.size() / 2;
  if (n == 0) return;
  // Closeness criterion: each point scores 1 / (its distance to the nearer box edge), so the
  // orientation whose box hugs the visible sides (one or two of a car's, thesis 5.1.3) wins.
  // Searched over [0, 90) degrees in fit_angles coarse steps, then refined around the best
  // in steps a sixth as large.
  constexpr float kMinDistance = 0.05F;
  struct Fit {
    float score = -1.0F;
    float angle = 0.0F;
    float lo1 = 0, hi1 = 0, lo2 = 0, hi2 = 0;
  };
  auto evaluate = [&](float a, Fit& best) {
    const float c = std::cos(a);
    const float s = std::sin(a);
    float lo1 = std::numeric_limits<float>::infinity(), hi1 = -lo1, lo2 = lo1, hi2 = -lo1;
    for (std::size_t i = 0; i < n; ++i) {
      const float p1 = c * xy[2 * i] + s * xy[2 * i + 1];
      const float p2 = -s * xy[2 * i] + c * xy[2 * i + 1];
      lo1 = std::min(lo1, p1);
      hi1 = std::max(hi1, p1);
      lo2 = std::min(lo2, p2);
      hi2 = std::max(hi2, p2);
    }
    float score = 0.0F;
    for (std::size_t i = 0; i < n; ++i) {
      const float p1 = c * xy[2 * i] + s * xy[2 * i + 1];
      const float p2 = -s * xy[2 * i] + c * xy[2 * i + 1];
      const float d1 = std::min(hi1 - p1, p1 - lo1);
      const float d2 = std::min(hi2 - p2, p2 - lo2);
      score += 1.0F / std::max(std::min(d1, d2), kMinDistance);
    }
    if (score > best.score) best = {score, a, lo1, hi1, lo2, hi2};
  };
  const float step = 0.5F * std::numbers::pi_v<float> / static_cast<float>(config_.fit_angles);
  Fit best;
  for (int k = 0; k < config_.fit_angles; ++k) evaluate(step * static_cast<float>(k), best);
  const float centre = best.angle;
  for (int k = -3; k <= 3; ++k) {
    if (k != 0) evaluate(centre + step * static_cast<float>(k) / 6.0F, best);
  }
  const float c = std::cos(best.angle);
  const float s = std::sin(best.angle);
  const float m1 = 0.5F * (best.lo1 + best.hi1);
  const float m2 = 0.5F * (best.lo2 + best.hi2);
  d.x_m = c * m1 - s * m2;
  d.y_m = s * m1 + c * m2;
  const float e1 = best.hi1 - best.lo1;
  const float e2 = best.hi2 - best.lo2;
  // the length's direction, in (-pi/2, pi/2]
  float yaw = e1 >= e2 ? best.angle : best.angle + 0.5F * std::numbers::pi_v<float>;
  yaw = std::remainder(yaw, std::numbers::pi_v<float>);
  if (yaw <= -0.5F * std::numbers::pi_v<float>) yaw += std::numbers::pi_v<float>;
  d.length_m = std::max(e1, e2);
  d.width_m = std::min(e1, e2);
  d.yaw_rad = yaw;
}

ObjectClass ObjectExtractor::classify_box(const Detection& d) const {
  const double size = std::max(d.length_m, d.width_m);
  if (size <= config_.pedestrian_max_size_m) {
    if (d.top_m >= config_.pedestrian_min_top_m && d.top_m <= config_.pedestrian_max_top_m) {
      return ObjectClass::Pedestrian;
    }
    return ObjectClass::Other;
  }
  if (size <= config_.vehicle_max_length_m && d.top_m >= config_.vehicle_min_top_m &&
      std::min(d.length_m, d.width_m) <= config_.vehicle_max_width_m) {
    return ObjectClass::Vehicle;
  }
  return ObjectClass::Other;
}

std::span<const Detection> ObjectExtractor::extract(std::span<const Point> points,
                                                    const terrain::TerrainClassifier& classifier) {
  stats_ = ObjectStats{};
  const std::span<const std::int32_t> cells_of = classifier.point_cells();
  const std::size_t n_points = std::min({points.size(), cells_of.size(), max_points_});
  const auto cells = object_cells_.size();
  if (classifier.config().geometry.cells != geometry_.cells) {
    throw std::invalid_argument("tracking.objects: the classifier's grid differs from the extractor's");
  }
  std::fill(object_cells_.begin(), object_cells_.end(), std::uint8_t{0});
  const auto lo = static_cast<float>(config_.min_height_m);
  const auto hi = static_cast<float>(config_.max_height_m);
  for (std::size_t i = 0; i < n_points; ++i) {
    const int c = cells_of[i];
    if (c < 0) continue;
    const float g = classifier.cell_ground(c);
    if (!std::isfinite(g)) continue;
    float x = 0, y = 0, z = 0;
    classifier.point_levelled(i, x, y, z);
    const float h = z - g;
    if (!(h >= lo && h <= hi)) continue;
    const auto cu = static_cast<std::size_t>(c);
    if (object_cells_[cu] == 0) top_[cu] = h;
    else top_[cu] = std::max(top_[cu], h);
    if (object_cells_[cu] < 255) ++object_cells_[cu];
    object_points_[static_cast<std::size_t>(stats_.object_points++)] = static_cast<std::int32_t>(i);
  }
  const std::span<const std::int32_t> object_points(object_points_.data(),
                                                    static_cast<std::size_t>(stats_.object_points));
  // 8-connected clusters of object cells
  std::fill(component_.begin(), component_.end(), -1);
  const int n = geometry_.cells;
  const int max_extent_cells = static_cast<int>(std::ceil(config_.max_extent_m / geometry_.cell_m));
  int clusters = 0;
  for (std::size_t start = 0; start < cells; ++start) {
    if (object_cells_[start] == 0 || component_[start] >= 0) continue;
    const int k = clusters++;
    std::size_t head = 0, tail = 0;
    queue_[tail++] = static_cast<std::int32_t>(start);
    component_[start] = k;
    int xmin = n, xmax = -1, ymin = n, ymax = -1;
    float top = 0.0F;
    while (head < tail) {
      const int c = queue_[head++];
      const int cx = c % n, cy = c / n;
      xmin = std::min(xmin, cx);
      xmax = std::max(xmax, cx);
      ymin = std::min(ymin, cy);
      ymax = std::max(ymax, cy);
      top = std::max(top, top_[static_cast<std::size_t>(c)]);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = cx + dx, ny = cy + dy;
          if (nx < 0 || ny < 0 || nx >= n || ny >= n) continue;
          const auto nc = static_cast<std::size_t>(ny * n + nx);
          if (object_cells_[nc] == 0 || component_[nc] >= 0) continue;
          component_[nc] = k;
          queue_[tail++] = static_cast<std::int32_t>(nc);
        }
      }
    }
    const auto ku = static_cast<std::size_t>(k);
    cluster_top_[ku] = top;
    cluster_box_[ku] = {xmin, ymin, xmax, ymax};
    cluster_points_[ku] = 0;
    const bool small = xmax - xmin + 1 <= max_extent_cells && ymax - ymin + 1 <= max_extent_cells;
    cluster_ok_[ku] = small ? 1 : 0;
    if (!small) ++stats_.too_large;
  }
  stats_.clusters = clusters;
  // group the object points by cluster (counting sort)
  for (const std::int32_t i : object_points) {
    const int c = cells_of[static_cast<std::size_t>(i)];
    ++cluster_points_[static_cast<std::size_t>(component_[static_cast<std::size_t>(c)])];
  }
  cluster_start_[0] = 0;
  for (int k = 0; k < clusters; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (cluster_ok_[ku] != 0 && cluster_points_[ku] < config_.min_points) {
      cluster_ok_[ku] = 0;
      ++stats_.too_small;
    }
    cluster_start_[ku + 1] = cluster_start_[ku] + (cluster_ok_[ku] != 0 ? cluster_points_[ku] : 0);
    cluster_fill_[ku] = cluster_start_[ku];
  }
  for (const std::int32_t i : object_points) {
    const int c = cells_of[static_cast<std::size_t>(i)];
    const auto k = static_cast<std::size_t>(component_[static_cast<std::size_t>(c)]);
    if (cluster_ok_[k] == 0) continue;
    float x = 0, y = 0, z = 0;
    classifier.point_levelled(static_cast<std::size_t>(i), x, y, z);
    const auto at = static_cast<std::size_t>(cluster_fill_[k]++);
    xy_[2 * at] = x;
    xy_[2 * at + 1] = y;
  }
  for (int k = 0; k < clusters; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (cluster_ok_[ku] == 0) continue;
    const auto begin = static_cast<std::size_t>(cluster_start_[ku]);
    const auto count = static_cast<std::size_t>(cluster_points_[ku]);
    // thin evenly to fit_max_points
    const auto cap = static_cast<std::size_t>(config_.fit_max_points);
    std::size_t m = 0;
    if (count <= cap) {
      std::copy_n(xy_.begin() + static_cast<std::ptrdiff_t>(2 * begin), 2 * count, fit_xy_.begin());
      m = count;
    } else {
      for (std::size_t j = 0; j < cap; ++j) {
        const std::size_t src = begin + j * count / cap;
        fit_xy_[2 * j] = xy_[2 * src];
        fit_xy_[2 * j + 1] = xy_[2 * src + 1];
      }
      m = cap;
    }
    Detection d;
    d.points = static_cast<int>(count);
    d.cluster = k;
    d.top_m = cluster_top_[ku];
    d.ix0 = cluster_box_[ku][0];
    d.iy0 = cluster_box_[ku][1];
    d.ix1 = cluster_box_[ku][2];
    d.iy1 = cluster_box_[ku][3];
    fit_box(std::span<const float>(fit_xy_.data(), 2 * m), d);
    d.cls = classify_box(d);
    if (d.cls == ObjectClass::Other) continue;
    if (stats_.detections >= config_.max_detections) {
      ++stats_.dropped;
      continue;
    }
    detections_[static_cast<std::size_t>(stats_.detections++)] = d;
  }
  return detections();
}

ChangeMaps::ChangeMaps(const GridGeometry& geometry) : geometry_(geometry) {
  require(geometry.cells > 0 && geometry.cell_m > 0.0, "the grid has no cells");
  const auto cells = static_cast<std::size_t>(geometry.num_cells());
  free_.assign(cells, 0);
  prev_free_.assign(cells, 0);
  object_.assign(cells, 0);
  prev_object_.assign(cells, 0);
}

void ChangeMaps::update(const ObjectExtractor& objects, const terrain::TerrainClassifier& classifier,
                        const egomotion::Pose2d* previous_from_current) {
  free_.swap(prev_free_);
  object_.swap(prev_object_);
  has_previous_ = previous_from_current != nullptr;
  if (has_previous_) {
    motion_ = *previous_from_current;
    cos_ = std::cos(motion_.yaw_rad);
    sin_ = std::sin(motion_.yaw_rad);
  }
  const int n = geometry_.cells;
  const std::span<const std::uint8_t> obj = objects.object_cells();
  for (std::size_t c = 0; c < obj.size(); ++c) object_[c] = obj[c] != 0 ? 1 : 0;
  // seen free: points, and no object points in it or its 8 neighbours
  for (int iy = 0; iy < n; ++iy) {
    for (int ix = 0; ix < n; ++ix) {
      bool f = classifier.cell_count(iy * n + ix) > 0;
      for (int y = std::max(0, iy - 1); f && y <= std::min(n - 1, iy + 1); ++y) {
        for (int x = std::max(0, ix - 1); x <= std::min(n - 1, ix + 1); ++x) {
          if (object_[static_cast<std::size_t>(y * n + x)] != 0) {
            f = false;
            break;
          }
        }
      }
      free_[static_cast<std::size_t>(iy * n + ix)] = f ? 1 : 0;
    }
  }
}

int ChangeMaps::previous_cell(int c) const {
  const int n = geometry_.cells;
  const double x = geometry_.center_m(c % n), y = geometry_.center_m(c / n);
  int ix = 0, iy = 0;
  if (!geometry_.cell_of(motion_.x_m + cos_ * x - sin_ * y, motion_.y_m + sin_ * x + cos_ * y, ix, iy)) return -1;
  return iy * n + ix;
}

int ChangeMaps::newly_occupied(const ObjectExtractor& objects, const Detection& d) const {
  if (!has_previous_ || d.cluster < 0) return 0;
  const int n = geometry_.cells;
  const std::span<const std::int32_t> comp = objects.cluster_of_cell();
  int count = 0;
  for (int iy = d.iy0; iy <= d.iy1; ++iy) {
    for (int ix = d.ix0; ix <= d.ix1; ++ix) {
      const int c = iy * n + ix;
      if (comp[static_cast<std::size_t>(c)] != d.cluster) continue;
      const int p = previous_cell(c);
      if (p >= 0 && prev_free_[static_cast<std::size_t>(p)] != 0) ++count;
    }
  }
  return count;
}

int ChangeMaps::vacated(double x, double y, double yaw, double length, double width) const {
  if (!has_previous_) return 0;
  int count = 0;
  // the box itself (a rectangle, whatever the object), not grown
  for_each_cell_in_shape(geometry_, ObjectClass::Vehicle, x, y, yaw, length, width, 0.0, [&](int cell) {
    if (free_[static_cast<std::size_t>(cell)] == 0) return;
    const int p = previous_cell(cell);
    if (p >= 0 && prev_object_[static_cast<std::size_t>(p)] != 0) ++count;
  });
  return count;
}

}  // namespace terraind::tracking
