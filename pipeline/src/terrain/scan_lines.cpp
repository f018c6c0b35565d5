// The classifier's passes along the scan lines (scan-line roughness) and across the rings
// (ring slope): how a scan's point order is read as the sensor's lasers.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "point_returns.hpp"
#include "terraind/pipeline/terrain/classifier.hpp"

namespace terraind::terrain {

using detail::usable_return;

// Scan-line roughness (Feature::ScanlineRoughness). The point order of a scan follows the
// sensor: consecutive returns of one laser lie `stride` entries apart (1 for ring-major files
// such as KITTI's, the number of rings for column-major ones such as RELLIS-3D's Ouster
// scans). The stride is the candidate whose sampled pairs most often lie within
// 1 % of the range + 2 cm of each other (a 0.6 deg step); none of them: no scan-line features.
// Points that name their laser (decoded from packets) need no stride: each laser's returns
// are its scan line.
void TerrainClassifier::scanlines(std::span<const Point> points, bool follow) {
  std::fill(scan_sum_.begin(), scan_sum_.end(), 0.0F);
  std::fill(scan_n_.begin(), scan_n_.end(), 0.0F);
  stride_ = 0;
  by_laser_ = false;
  if (!follow) return;
  const std::size_t n = last_points_;
  auto valid = [&](std::size_t i) { return point_cell_[i] >= 0; };
  auto near = [&](std::size_t a, std::size_t b, float scale) {
    const Point& p = points[a];
    const Point& q = points[b];
    const float dx = p.x_m - q.x_m, dy = p.y_m - q.y_m, dz = p.z_m - q.z_m;
    const float r = std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m);
    const float lim = scale * (0.01F * r + 0.02F);
    return dx * dx + dy * dy + dz * dz < lim * lim;
  };
  // Points decoded from packets name their laser (KITTI-layout files do not: all 0); their
  // zero returns are dropped, so no fixed stride holds, but each laser's returns follow one
  // another in the point order.
  for (std::size_t i = 0, seen = 0; i < n && seen < 4096 && !by_laser_; ++i) {
    if (!valid(i)) continue;
    ++seen;
    by_laser_ = points[i].laser != 0;
  }
  if (by_laser_) {
    // the two previous returns of each laser (first returns only: a dual pair's second
    // return lies behind the first); the second difference belongs to the middle one
    std::array<std::int32_t, 256> last{}, before{};
    last.fill(-1);
    before.fill(-1);
    for (std::size_t i = 0; i < n; ++i) {
      const Point& p = points[i];
      if (p.return_index != 0 || !usable_return(p)) continue;
      const std::size_t l = p.laser;
      const std::int32_t a = before[l], b = last[l];
      before[l] = b;
      last[l] = static_cast<std::int32_t>(i);
      if (a < 0 || b < 0) continue;
      const auto au = static_cast<std::size_t>(a), bu = static_cast<std::size_t>(b);
      if (!valid(au) || !valid(bu) || !valid(i) || !near(au, i, 2.0F)) continue;
      const float d = point_z_[3 * bu + 2] - 0.5F * (point_z_[3 * au + 2] + point_z_[3 * i + 2]);
      const auto c = static_cast<std::size_t>(point_cell_[bu]);
      scan_sum_[c] += std::abs(d);
      scan_n_[c] += 1.0F;
    }
    return;
  }
  static constexpr int kStrides[] = {1, 16, 32, 64, 128};
  int best = 0, pairs_best = 1;
  const std::size_t step = std::max<std::size_t>(1, n / 2000);
  for (int s : kStrides) {
    const auto su = static_cast<std::size_t>(s);
    int pairs = 0, close = 0;
    for (std::size_t i = 0; i + su < n; i += step) {
      if (!valid(i) || !valid(i + su)) continue;
      ++pairs;
      close += near(i, i + su, 1.0F) ? 1 : 0;
    }
    if (pairs > 0 && close * pairs_best > best * pairs) {  // the highest share of close pairs
      best = close;
      pairs_best = pairs;
      stride_ = s;
    }
  }
  if (stride_ == 0 || 2 * best < pairs_best) {  // under half the pairs close: no scan lines
    stride_ = 0;
    return;
  }
  const auto su = static_cast<std::size_t>(stride_);
  for (std::size_t i = su; i + su < n; ++i) {
    if (!valid(i) || !valid(i - su) || !valid(i + su) || !near(i - su, i + su, 2.0F)) continue;
    const float d = point_z_[3 * i + 2] - 0.5F * (point_z_[3 * (i - su) + 2] + point_z_[3 * (i + su) + 2]);
    const auto c = static_cast<std::size_t>(point_cell_[i]);
    scan_sum_[c] += std::abs(d);
    scan_n_[c] += 1.0F;
  }
}

namespace {

// Pseudo-angle of the direction (x, y), monotonic in the angle: [0, 4) counter-clockwise from
// +x, without a trigonometric call per point.
float diamond_angle(float x, float y) {
  const float s = std::abs(x) + std::abs(y);
  if (s == 0.0F) return 0.0F;
  if (y >= 0.0F) return x >= 0.0F ? y / s : 1.0F - x / s;
  return x < 0.0F ? 2.0F - y / s : 3.0F + x / s;
}

}  // namespace

// Ring slope (Feature::RingSlope). Needs scan lines. Each point's ring: its laser where the
// points name it (decoded packets; the partner found by azimuth bin as below); in a
// column-major scan (stride s > 1) the index modulo s; in a ring-major one (s = 1) a new ring
// starts where the azimuth, counted from the first return in the sense of rotation, falls back
// by more than half a turn (the rings of a file start where the scan does). The
// rings are ordered by their mean elevation; a point's partner is the return of the ring
// next above it in the same column, or, ring-major, in the nearest azimuth bin within two.
void TerrainClassifier::ring_slopes(std::span<const Point> points, bool follow) {
  std::fill(ring_sum_.begin(), ring_sum_.end(), 0.0F);
  std::fill(ring_n_.begin(), ring_n_.end(), 0.0F);
  rings_ = 0;
  if (!follow || !has_scan_lines()) return;
  const std::size_t n = last_points_;
  constexpr std::size_t kMinRingPoints = 16;
  constexpr float kMaxStep2 = 3.0F * 3.0F;
  constexpr float kBinsPerUnit = kAzimuthBins / 4;
  const bool ring_major = stride_ == 1;
  if (stride_ > kMaxRings) return;
  std::array<double, kMaxRings> elev{};
  std::array<int, kMaxRings> elev_n{};
  auto usable = [&](std::size_t i) {  // a return with an azimuth
    const Point& p = points[i];
    return within_range(p) && (p.x_m != 0.0F || p.y_m != 0.0F);  // finite, not the zero point
  };
  // Ring-major: azimuth relative to the scan's first return, in the sense of rotation (from
  // the first returns' steps): each ring runs from about 0 up to 4 and drops back at the next.
  float a0 = 0.0F, sense = 1.0F;
  if (ring_major) {
    auto wrap = [](float d) { return d > 2.0F ? d - 4.0F : d <= -2.0F ? d + 4.0F : d; };
    float prev = -1.0F, turn = 0.0F;
    int seen = 0;
    for (std::size_t i = 0; i < n && seen < 1000; ++i) {
      if (!usable(i)) continue;
      const float a = diamond_angle(points[i].x_m, points[i].y_m);
      if (prev < 0.0F) a0 = a; else turn += wrap(a - prev);
      prev = a;
      ++seen;
    }
    sense = turn < 0.0F ? -1.0F : 1.0F;
  }
  // No margin before the first return: a ring that starts a little before it gives its first
  // few returns to the ring before, while a margin would split off the end of every ring that
  // reaches round into it (decoded HDL-64E frames: a 65th "ring" of 6 returns).
  // A ring's row of the azimuth table is cleared when the ring first writes into it.
  std::array<bool, kMaxRings> row_ready{};
  int ring = 0, rings = 0;
  std::size_t since = 0;
  float prev = -1.0F;
  // One pass: each point's ring, azimuth bin and horizontal range; the rings' mean
  // elevation; ring-major, each ring's returns by azimuth bin.
  for (std::size_t i = 0; i < n; ++i) {
    ring_of_[i] = -1;
    if (!usable(i)) continue;
    const Point& p = points[i];
    int r = 0;
    if (by_laser_) {
      if (p.return_index != 0 || p.laser >= kMaxRings) continue;
      r = p.laser;
      ring_bin_[i] = static_cast<std::int16_t>(std::min(p.azimuth_cdeg * kAzimuthBins / 36000, kAzimuthBins - 1));
    } else if (ring_major) {
      const float a = diamond_angle(p.x_m, p.y_m);
      float rel = sense * (a - a0);
      if (rel < 0.0F) rel += 4.0F;
      if (rel >= 4.0F) rel -= 4.0F;
      if (prev >= 0.0F && prev - rel > 2.0F && since >= kMinRingPoints) {
        ++ring;
        since = 0;
        if (ring >= kMaxRings) return;  // not a ring-major scan after all
      }
      prev = rel;
      ++since;
      r = ring;
      ring_bin_[i] = static_cast<std::int16_t>(std::min(static_cast<int>(a * kBinsPerUnit), kAzimuthBins - 1));
    } else {
      r = static_cast<int>(i % static_cast<std::size_t>(stride_));
    }
    ring_of_[i] = static_cast<std::int16_t>(r);
    rings = std::max(rings, r + 1);
    const float rh = std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m);
    ring_range_[i] = rh;
    if (point_cell_[i] < 0 || rh < 0.5F) continue;
    const auto ru = static_cast<std::size_t>(r);
    elev[ru] += static_cast<double>(point_z_[3 * i + 2] / rh);
    ++elev_n[ru];
    if (ring_major || by_laser_) {
      std::int32_t* row = ring_table_.data() + ru * kAzimuthBins;
      if (!row_ready[ru]) {
        std::fill_n(row, kAzimuthBins, -1);
        row_ready[ru] = true;
      }
      row[ring_bin_[i]] = static_cast<std::int32_t>(i);
    }
  }
  // ring_up_[r]: the ring next above r by mean elevation (-1: the top one, or no returns)
  std::array<int, kMaxRings> order{};
  int used = 0;
  for (int r = 0; r < rings; ++r) {
    if (elev_n[static_cast<std::size_t>(r)] >= static_cast<int>(kMinRingPoints)) {  // not a fragment
      elev[static_cast<std::size_t>(r)] /= elev_n[static_cast<std::size_t>(r)];
      order[static_cast<std::size_t>(used++)] = r;
    }
    ring_up_[static_cast<std::size_t>(r)] = -1;
  }
  std::sort(order.begin(), order.begin() + used,
            [&](int a, int b) { return elev[static_cast<std::size_t>(a)] < elev[static_cast<std::size_t>(b)]; });
  rings_ = used;
  for (int k = 0; k + 1 < used; ++k) {
    ring_up_[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])] = order[static_cast<std::size_t>(k + 1)];
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (point_cell_[i] < 0 || ring_of_[i] < 0) continue;
    const int up = ring_up_[static_cast<std::size_t>(ring_of_[i])];
    if (up < 0) continue;
    std::int64_t q = -1;
    if (ring_major || by_laser_) {
      const int b = ring_bin_[i];
      const std::int32_t* row = ring_table_.data() + static_cast<std::size_t>(up) * kAzimuthBins;
      for (const int off : {0, 1, -1, 2, -2}) {
        const int bb = (b + off + kAzimuthBins) % kAzimuthBins;
        if (row[bb] >= 0) {
          q = row[bb];
          break;
        }
      }
    } else {
      q = static_cast<std::int64_t>(i) - ring_of_[i] + up;
    }
    if (q < 0 || static_cast<std::size_t>(q) >= n || point_cell_[static_cast<std::size_t>(q)] < 0) continue;
    const auto qu = static_cast<std::size_t>(q);
    const float dr = ring_range_[qu] - ring_range_[i];
    const float dz = point_z_[3 * qu + 2] - point_z_[3 * i + 2];
    if (dr * dr + dz * dz > kMaxStep2 || (dr == 0.0F && dz == 0.0F)) continue;
    float slope = dz / (std::abs(dr) + std::abs(dz));
    if (dr < 0.0F) slope = (dz >= 0.0F ? 2.0F : -2.0F) - slope;
    const auto c = static_cast<std::size_t>(point_cell_[i]);
    ring_sum_[c] += slope;
    ring_n_[c] += 1.0F;
  }
}

}  // namespace terraind::terrain
