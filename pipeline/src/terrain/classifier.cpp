#include "terraind/pipeline/terrain/classifier.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "point_returns.hpp"
#include "terraind/pipeline/levelling.hpp"
#include "terraind/pipeline/mrf/sampler.hpp"

namespace terraind::terrain {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

using detail::has_return;
using detail::usable_return;

double cpu_now_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);  // includes the sampler's worker threads
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Offsets of the log transforms (Feature docs): keep the logs finite on perfectly flat cells
// and set the scale below which differences stop mattering (sensor noise ~1-2 cm).
constexpr float kRoughEps = 0.001F;
constexpr float kHeightEps = 0.02F;
constexpr float kGroundEps = 0.05F;

// alpha * E_f (eq. 4.4, 4.5) of every cell for Street, Rough, Obstacle (3 floats per cell,
// kSampledLabels order), 0 for cells without data: the initial labels and the per-point
// rule's fallback use it; the samplers compute their own.
void feature_energies(const mrf::Problem& p, std::span<float> energy) {
  const int k = p.model.num_features;
  const std::size_t cells = static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height);
  const mrf::UnaryCoefficients coefficients = mrf::unary_coefficients(p);
  for (std::size_t c = 0; c < cells; ++c) {
    const float* f = p.features.data() + c * static_cast<std::size_t>(k);
    for (int li = 0; li < mrf::kNumSampled; ++li) {
      energy[c * 3 + static_cast<std::size_t>(li)] =
          p.state[c] == mrf::CellState::Data ? mrf::unary_energy(coefficients, f, li) : 0.0F;
    }
  }
}

}  // namespace

std::string_view feature_name(Feature f) {
  switch (f) {
    case Feature::Roughness: return "roughness";
    case Feature::HeightDifference: return "height_difference";
    case Feature::GroundHeight: return "ground_height";
    case Feature::Intensity: return "intensity";
    case Feature::TopHeight: return "top_height";
    case Feature::LocalRelief: return "local_relief";
    case Feature::AreaIntensity: return "area_intensity";
    case Feature::AreaRelief: return "area_relief";
    case Feature::ScanlineRoughness: return "scanline_roughness";
    case Feature::AreaScanline: return "area_scanline";
    case Feature::AreaTop: return "area_top";
    case Feature::RingSlope: return "ring_slope";
  }
  return "?";
}

std::optional<Feature> feature_from_name(std::string_view name) {
  for (int i = 0; i < kNumFeatureKinds; ++i) {
    const auto f = static_cast<Feature>(i);
    if (feature_name(f) == name) return f;
  }
  return std::nullopt;
}

TerrainClassifier::TerrainClassifier(const ClassifierConfig& config, const Model& model)
    : config_(config), model_(model), n_(config.geometry.cells) {
  if (n_ < 3 || n_ > 2000) throw std::invalid_argument("grid must have 3..2000 cells per side");
  if (model.num_features < 1 || model.num_features > mrf::kMaxFeatures) {
    throw std::invalid_argument("model must use 1.." + std::to_string(mrf::kMaxFeatures) + " features");
  }
  for (int l = 1; l < kNumTerrain; ++l) {
    for (int k = 0; k < model.num_features; ++k) {
      const float sd = model.gaussians.stddev[static_cast<std::size_t>(l)][static_cast<std::size_t>(k)];
      if (!(sd > 0.0F) || !std::isfinite(sd)) {
        throw std::invalid_argument("model standard deviations must be positive and finite");
      }
    }
  }
  if (config.runs < 1 || config.runs > kMaxRuns) {
    throw std::invalid_argument("runs must be 1.." + std::to_string(kMaxRuns));
  }
  if (config.min_points < 1) throw std::invalid_argument("min_points must be at least 1");
  if (config.intensity_rescale_scans < 1 || config.intensity_rescale_scans > kMaxRescaleScans) {
    throw std::invalid_argument("intensity_rescale_scans must be 1.." + std::to_string(kMaxRescaleScans));
  }
  rescaled_scans_.assign(static_cast<std::size_t>(config.intensity_rescale_scans), {0.0, 0.0});
  if (config.self_filter.enabled) {
    const auto& b = config.self_filter;
    if (!(b.x_min_m < b.x_max_m) || !(b.y_min_m < b.y_max_m) || !(b.z_min_m < b.z_max_m)) {
      throw std::invalid_argument("self-filter box: each minimum must be below its maximum");
    }
  }
  // Span of feature k's three Gaussians: [lowest mean - 4 sd, highest mean + 4 sd].
  auto span_of = [&model](std::size_t ku, float& lo, float& hi) {
    lo = kInf;
    hi = -kInf;
    for (Terrain l : mrf::kSampledLabels) {
      const auto lu = static_cast<std::size_t>(l);
      lo = std::min(lo, model.gaussians.mean[lu][ku] - 4.0F * model.gaussians.stddev[lu][ku]);
      hi = std::max(hi, model.gaussians.mean[lu][ku] + 4.0F * model.gaussians.stddev[lu][ku]);
    }
  };
  // Plausible range of a scan's mean intensity for the model: the span of its intensity
  // features' Gaussians, when it has one, and at least a quarter of the lowest label mean.
  // Where the standard deviations are as large as the means (RELLIS-3D: 0.001-0.004, sd
  // 0.001-0.002) the span reaches below zero, and only the ratio catches units a hundred or a
  // thousand times smaller; a scene moves the mean far less (the 50 SemanticKITTI scans lie
  // within 0.27-0.31 of 0-1).
  constexpr float kUnitsFactor = 4.0F;
  for (int k = 0; k < model.num_features; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (!is_intensity_feature(model.features[ku])) {
      continue;
    }
    float lo = 0.0F, hi = 0.0F;
    span_of(ku, lo, hi);
    float lowest_mean = kInf;
    for (Terrain l : mrf::kSampledLabels) {
      lowest_mean = std::min(lowest_mean, model.gaussians.mean[static_cast<std::size_t>(l)][ku]);
    }
    if (lowest_mean > 0.0F) lo = std::max(lo, lowest_mean / kUnitsFactor);
    intensity_lo_ = std::max(intensity_lo_, lo);
    intensity_hi_ = std::min(intensity_hi_, hi);
  }
  if (!(config.intensity_scale > 0.0) || !std::isfinite(config.intensity_scale)) {
    throw std::invalid_argument("intensity_scale must be positive and finite");
  }
  // Least informative value per feature: grid search over the span of the three Gaussians.
  for (int k = 0; k < model.num_features; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    float lo = 0.0F, hi = 0.0F;
    span_of(ku, lo, hi);
    float best = lo, best_spread = kInf;
    for (int i = 0; i <= 4000; ++i) {
      const float f = lo + (hi - lo) * static_cast<float>(i) / 4000.0F;
      float emin = kInf, emax = -kInf;
      for (Terrain l : mrf::kSampledLabels) {
        const auto lu = static_cast<std::size_t>(l);
        const float sd = model.gaussians.stddev[lu][ku];
        const float d = f - model.gaussians.mean[lu][ku];
        const float e = d * d / (2.0F * sd * sd) + std::log(sd);
        emin = std::min(emin, e);
        emax = std::max(emax, e);
      }
      if (emax - emin < best_spread) {
        best_spread = emax - emin;
        best = f;
      }
    }
    neutral_[ku] = best;
  }
  // sensor axes to the levelled frame (yaw kept: the grid keeps the sensor's own x and y)
  rot_ = levelling_rotation(config.mount_roll_deg, config.mount_pitch_deg);

  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  point_cell_.assign(config.max_points, -1);
  point_z_.assign(config.max_points * 3, 0.0F);
  count_.assign(cells, 0);
  zmin_.assign(cells, kInf);
  zmax_.assign(cells, -kInf);
  isum_.assign(cells, 0.0F);
  moments_.assign(cells, {});
  plane_.assign(cells, {});
  absdev_.assign(cells, 0.0F);
  ground_.assign(cells, kInf);
  cell_ground_.assign(cells, kInf);
  reached_.assign(cells, 0);
  area_.assign(cells, {});
  area_row_.assign(cells, {});
  scan_sum_.assign(cells, 0.0F);
  scan_n_.assign(cells, 0.0F);
  ring_of_.assign(config.max_points, -1);
  ring_bin_.assign(config.max_points, 0);
  ring_range_.assign(config.max_points, 0.0F);
  ring_table_.assign(static_cast<std::size_t>(kMaxRings) * kAzimuthBins, -1);
  ring_sum_.assign(cells, 0.0F);
  ring_n_.assign(cells, 0.0F);
  for (int j = 0; j < model.num_features; ++j) {
    const Feature f = model.features[static_cast<std::size_t>(j)];
    uses_ring_slope_ = uses_ring_slope_ || f == Feature::RingSlope;
    uses_scan_lines_ = uses_scan_lines_ || is_scanline_feature(f);
  }
  queue_.assign(cells, 0);
  scratch_.assign(cells, kInf);
  all_features_.assign(cells * kNumFeatureKinds, 0.0F);
  dist2_.assign(cells, kInf);
  problem_.width = n_;
  problem_.height = n_;
  problem_.model = model.gaussians;
  problem_.model.num_features = model.num_features;
  for (std::size_t li = 0; li < mrf::kSampledLabels.size(); ++li) {
    problem_.model.bias[static_cast<std::size_t>(mrf::kSampledLabels[li])] = config.label_bias[li];
  }
  // The unmeasured rates belong with marginalisation: with imputed values no feature is
  // missing, and every cell would pay the "measured" term.
  if (!config.marginalise_unmeasured) problem_.model.unmeasured = {};
  problem_.alpha = config.alpha;
  problem_.beta = config.beta;
  problem_.beta_diag = config.beta / std::sqrt(2.0F);
  problem_.state.assign(cells, mrf::CellState::Fixed);
  problem_.carried.reserve(cells);
  problem_.trail_prior.reserve(cells);
  problem_.features.assign(cells * static_cast<std::size_t>(model.num_features), 0.0F);
  energy_.assign(cells * 3, 0.0F);
  grid_ = LabelGrid(config.geometry);
  mrf::SamplerConfig sc;
  sc.max_width = n_;
  sc.max_height = n_;
  sc.threads = config.threads;
  sc.pool_min_cells = config.pool_min_cells;
  sampler_ = mrf::make_sampler(config.sampler, sc);
  if (!sampler_) throw std::invalid_argument("unknown sampler '" + config.sampler + "'");
  if (config.pool_choose_scans < 0 || config.pool_choose_scans > kMaxPoolChooseScans) {
    throw std::invalid_argument("pool_choose_scans must be 0.." + std::to_string(kMaxPoolChooseScans));
  }
  pool_choice_.pool_threads = sampler_->max_threads();
  pool_choice_.trial = config.pool_choose_scans > 0 && config.sampler == "production" && pool_choice_.pool_threads > 1;
  if (pool_choice_.trial) {
    pool_choice_.scans = config.pool_choose_scans;
    trial_ms_.assign(2 * static_cast<std::size_t>(config.pool_choose_scans), 0.0F);
  }
  if (config.runs > 1) {
    run_start_.assign(cells, Terrain::Unknown);
    run_votes_.assign(cells, {});
  }
}

TerrainClassifier::~TerrainClassifier() = default;

void TerrainClassifier::bin(std::span<const Point> points) {
  std::fill(count_.begin(), count_.end(), 0);
  std::fill(zmin_.begin(), zmin_.end(), kInf);
  std::fill(zmax_.begin(), zmax_.end(), -kInf);
  std::fill(isum_.begin(), isum_.end(), 0.0F);
  std::fill(moments_.begin(), moments_.end(), std::array<float, 9>{});
  const std::size_t n = std::min(points.size(), config_.max_points);
  last_points_ = n;
  stats_.points = points.size();
  stats_.dropped = points.size() - n;
  stats_.no_return = 0;
  stats_.in_grid = 0;
  stats_.self_filtered = 0;
  stats_.bad_intensity = 0;
  stats_.beyond_range = 0;
  const SelfFilterBox& self = config_.self_filter;
  const auto& R = rot_;
  const auto& g = config_.geometry;
  const float origin = static_cast<float>(g.origin_m());
  const float inv_cell = static_cast<float>(1.0 / g.cell_m);
  const float cell = static_cast<float>(g.cell_m);
  const auto iscale = static_cast<float>(config_.intensity_scale);
  const auto n_cells_f = static_cast<float>(n_);
  for (std::size_t i = 0; i < n; ++i) {
    const Point& p = points[i];
    point_cell_[i] = -1;
    // One test for the common case; the rare rejects are told apart after it.
    if (!(usable_return(p) && p.intensity >= 0.0F && p.intensity <= kMaxIntensity)) {  // NaN too
      if (!has_return(p)) ++stats_.no_return;
      else if (!within_range(p)) ++stats_.beyond_range;
      else ++stats_.bad_intensity;
      continue;
    }
    // The vehicle's own returns (sensor frame, before levelling): a car body or roof rack
    // 1 m above the road would make the cells beside the vehicle Obstacle.
    if (self.enabled && self.contains(p.x_m, p.y_m, p.z_m)) {
      ++stats_.self_filtered;
      continue;
    }
    const float x = R[0] * p.x_m + R[1] * p.y_m + R[2] * p.z_m;
    const float y = R[3] * p.x_m + R[4] * p.y_m + R[5] * p.z_m;
    const float z = R[6] * p.x_m + R[7] * p.y_m + R[8] * p.z_m;
    const float fx = (x - origin) * inv_cell;
    const float fy = (y - origin) * inv_cell;
    // compared as floats first: a far return's coordinate may have no int (1e10 m, 3e38 m)
    if (!(fx >= 0.0F && fx < n_cells_f) || !(fy >= 0.0F && fy < n_cells_f)) continue;
    const int ix = static_cast<int>(fx);  // fx < n_, which a float holds exactly: ix < n_
    const int iy = static_cast<int>(fy);
    const int c = iy * n_ + ix;
    const auto cu = static_cast<std::size_t>(c);
    point_cell_[i] = c;
    ++stats_.in_grid;
    // cell-centred coordinates keep the plane-fit sums well conditioned in float
    const float dx = x - (origin + (static_cast<float>(ix) + 0.5F) * cell);
    const float dy = y - (origin + (static_cast<float>(iy) + 0.5F) * cell);
    point_z_[3 * i] = dx;
    point_z_[3 * i + 1] = dy;
    point_z_[3 * i + 2] = z;
    ++count_[cu];
    zmin_[cu] = std::min(zmin_[cu], z);
    zmax_[cu] = std::max(zmax_[cu], z);
    isum_[cu] += p.intensity * iscale;
    auto& m = moments_[cu];
    m[0] += dx; m[1] += dy; m[2] += z;
    m[3] += dx * dx; m[4] += dx * dy; m[5] += dy * dy;
    m[6] += dx * z; m[7] += dy * z; m[8] += z * z;
  }
  self_filtered_total_ += stats_.self_filtered;
  double intensity_sum = 0.0;
  for (const float s : isum_) intensity_sum += static_cast<double>(s);
  stats_.mean_intensity = stats_.in_grid > 0
                              ? static_cast<float>(intensity_sum / static_cast<double>(stats_.in_grid))
                              : std::numeric_limits<float>::quiet_NaN();
  stats_.intensity_out_of_model_range =
      stats_.in_grid > 0 &&
      !(stats_.mean_intensity >= intensity_lo_ && stats_.mean_intensity <= intensity_hi_);
  stats_.intensity_rescale = 1.0F;
  stats_.intensity_rescale_scans = 0;
  stats_.intensity_features_dropped = false;
  if (stats_.intensity_out_of_model_range) {
    const float target = model_.intensity_scan_mean;
    const double own_factor = static_cast<double>(target) / static_cast<double>(stats_.mean_intensity);
    const bool can_rescale = config_.intensity_mismatch == IntensityMismatch::Rescale && std::isfinite(target) &&
                             target > 0.0F && std::isfinite(stats_.mean_intensity) && stats_.mean_intensity > 0.0F &&
                             own_factor >= kMinIntensityRescale && own_factor <= kMaxIntensityRescale;
    if (can_rescale) {
      // Every intensity sum, so every intensity feature, scaled by one factor: the mean of the
      // last rescaled scans becomes the training scans' (isum_ is all that the features read of
      // the intensities). The ring is summed afresh each time: no running sum to drift.
      rescaled_scans_[rescaled_next_] = {intensity_sum, static_cast<double>(stats_.in_grid)};
      rescaled_next_ = (rescaled_next_ + 1) % rescaled_scans_.size();
      rescaled_held_ = std::min(rescaled_held_ + 1, rescaled_scans_.size());
      double sum = 0.0, held_points = 0.0;
      for (std::size_t k = 0; k < rescaled_held_; ++k) {
        sum += rescaled_scans_[k][0];
        held_points += rescaled_scans_[k][1];
      }
      const auto factor = static_cast<float>(static_cast<double>(target) * held_points / sum);
      for (float& s : isum_) s *= factor;
      stats_.intensity_rescale = factor;
      stats_.intensity_rescale_scans = static_cast<int>(rescaled_held_);
    } else {
      stats_.intensity_features_dropped = config_.intensity_mismatch != IntensityMismatch::Keep;
    }
  }
}

void TerrainClassifier::features() {
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  const float cell = static_cast<float>(config_.geometry.cell_m);
  // Ridge on the slopes (per point, in units of the cell's second moment): a cell crossed by
  // one scan ring (points on a line) gets zero slope across the line instead of a singular fit.
  const float ridge = 0.001F * cell * cell;
  for (std::size_t c = 0; c < cells; ++c) {
    const int cnt = count_[c];
    absdev_[c] = 0.0F;
    if (cnt == 0) continue;
    const auto& m = moments_[c];
    const float nf = static_cast<float>(cnt);
    const float mx = m[0] / nf, my = m[1] / nf, mz = m[2] / nf;
    if (cnt < 3) {
      plane_[c] = {mz, 0.0F, 0.0F};
      continue;
    }
    // Least squares z = a + b dx + c dy, centred: covariances of (dx, dy) and with z.
    const float cxx = m[3] / nf - mx * mx + ridge;
    const float cxy = m[4] / nf - mx * my;
    const float cyy = m[5] / nf - my * my + ridge;
    const float cxz = m[6] / nf - mx * mz;
    const float cyz = m[7] / nf - my * mz;
    const float det = cxx * cyy - cxy * cxy;
    float b = 0.0F, cc = 0.0F;
    if (det > 1e-12F) {
      b = (cyy * cxz - cxy * cyz) / det;
      cc = (cxx * cyz - cxy * cxz) / det;
    }
    plane_[c] = {mz - b * mx - cc * my, b, cc};
  }
  // Second pass: mean absolute deviation from the plane (the roughness of Feature docs).
  for (std::size_t i = 0; i < last_points_; ++i) {
    const int c = point_cell_[i];
    if (c < 0) continue;
    const auto& pl = plane_[static_cast<std::size_t>(c)];
    const float r = point_z_[3 * i + 2] - (pl[0] + pl[1] * point_z_[3 * i] + pl[2] * point_z_[3 * i + 1]);
    absdev_[static_cast<std::size_t>(c)] += std::abs(r);
  }
  // Local ground: lowest point within ground_radius_m (square window, separable min filter).
  const int rg = std::max(0, static_cast<int>(std::lround(config_.ground_radius_m / config_.geometry.cell_m)));
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      float v = kInf;
      const int a = std::max(0, ix - rg), b = std::min(n_ - 1, ix + rg);
      for (int j = a; j <= b; ++j) v = std::min(v, zmin_[static_cast<std::size_t>(iy * n_ + j)]);
      scratch_[static_cast<std::size_t>(iy * n_ + ix)] = v;
    }
  }
  for (int iy = 0; iy < n_; ++iy) {
    const int a = std::max(0, iy - rg), b = std::min(n_ - 1, iy + rg);
    for (int ix = 0; ix < n_; ++ix) {
      float v = kInf;
      for (int j = a; j <= b; ++j) v = std::min(v, scratch_[static_cast<std::size_t>(j * n_ + ix)]);
      ground_[static_cast<std::size_t>(iy * n_ + ix)] = v;
    }
  }
  ground_surface();
  area_sums();
  for (std::size_t c = 0; c < cells; ++c) {
    const int cnt = count_[c];
    if (cnt < config_.min_points || cnt == 0) continue;
    float* f = all_features_.data() + c * kNumFeatureKinds;
    const float nf = static_cast<float>(cnt);
    const float gz = cell_ground_[c];
    f[static_cast<int>(Feature::Roughness)] = std::log(kRoughEps + absdev_[c] / nf);
    f[static_cast<int>(Feature::HeightDifference)] = std::log(kHeightEps + zmax_[c] - zmin_[c]);
    f[static_cast<int>(Feature::GroundHeight)] = std::log(kGroundEps + std::max(0.0F, zmin_[c] - gz));
    f[static_cast<int>(Feature::Intensity)] = isum_[c] / nf;
    f[static_cast<int>(Feature::TopHeight)] = std::log(kGroundEps + std::max(0.0F, zmax_[c] - gz));
    f[static_cast<int>(Feature::LocalRelief)] = std::log(kGroundEps + zmin_[c] - ground_[c]);
    const auto& a = area_[c];  // sum intensity, points, sum zmin, sum zmin^2, cells
    f[static_cast<int>(Feature::AreaIntensity)] = a[0] / a[1];
    const float mz = a[2] / a[4];
    f[static_cast<int>(Feature::AreaRelief)] = std::log(0.01F + std::sqrt(std::max(0.0F, a[3] / a[4] - mz * mz)));
    constexpr float kScanEps = 0.0005F;
    f[static_cast<int>(Feature::ScanlineRoughness)] = std::log(kScanEps + scan_sum_[c] / std::max(1.0F, scan_n_[c]));
    f[static_cast<int>(Feature::AreaScanline)] = std::log(kScanEps + a[5] / std::max(1.0F, a[6]));
    float top = zmax_[c];
    const int cx = static_cast<int>(c) % n_, cy = static_cast<int>(c) / n_;
    for (int y = std::max(0, cy - 1); y <= std::min(n_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(n_ - 1, cx + 1); ++x) {
        top = std::max(top, zmax_[static_cast<std::size_t>(y * n_ + x)]);
      }
    }
    f[static_cast<int>(Feature::AreaTop)] = std::log(kGroundEps + std::max(0.0F, top - gz));
    f[static_cast<int>(Feature::RingSlope)] = ring_sum_[c] / std::max(1.0F, ring_n_[c]);
  }
}

// Box sums over the 5x5 cells around each cell (separable: rows, then columns) for the area
// features. zmin is taken relative to the cell's own lowest point so the float sums of squares
// stay exact enough.
void TerrainClassifier::area_sums() {
  constexpr int kR = 2;
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      std::array<float, 7> acc{};
      for (int j = std::max(0, ix - kR); j <= std::min(n_ - 1, ix + kR); ++j) {
        const auto cj = static_cast<std::size_t>(iy * n_ + j);
        if (count_[cj] == 0) continue;
        acc[0] += isum_[cj];
        acc[1] += static_cast<float>(count_[cj]);
        acc[2] += zmin_[cj];
        acc[3] += zmin_[cj] * zmin_[cj];
        acc[4] += 1.0F;
        acc[5] += scan_sum_[cj];
        acc[6] += scan_n_[cj];
      }
      area_row_[static_cast<std::size_t>(iy * n_ + ix)] = acc;
    }
  }
  for (std::size_t c = 0; c < cells; ++c) area_[c] = {};
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      auto& out = area_[static_cast<std::size_t>(iy * n_ + ix)];
      for (int j = std::max(0, iy - kR); j <= std::min(n_ - 1, iy + kR); ++j) {
        const auto& r = area_row_[static_cast<std::size_t>(j * n_ + ix)];
        for (std::size_t k = 0; k < out.size(); ++k) out[k] += r[k];
      }
    }
  }
}

// Ground elevation of every cell, from its lowest points and its neighbours' (issue 4's
// per-point rule, also the reference of the height features):
// 1. seeds: cells whose lowest point lies within ground_seed_m of the lowest point within
//    ground_radius_m (ground_);
// 2. the ground grows from the seeds to neighbouring cells whose lowest point differs from
//    the ground reached so far by at most ground_step_m per cell (diagonals sqrt 2 times
//    that): slopes and kerbs are followed, car bodies, walls and tree crowns are not; with
//    ground_rise_m, also at most that far above the growth path's lower cone of slope
//    ground_rise_slope (low vegetation and guardrails beside the road are not climbed);
// 3. a cell the ground did not reach takes the mean ground of the reached cells within 3
//    cells, else the local minimum ground_.
void TerrainClassifier::ground_surface() {
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  const float seed = static_cast<float>(config_.ground_seed_m);
  const float step = static_cast<float>(config_.ground_step_m);
  const float rise = static_cast<float>(config_.ground_rise_m);
  const float cone_step = static_cast<float>(config_.ground_rise_slope * config_.geometry.cell_m);
  std::size_t head = 0, tail = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    reached_[c] = 0;
    cell_ground_[c] = kInf;
    if (count_[c] > 0 && zmin_[c] - ground_[c] <= seed) {
      reached_[c] = 1;
      cell_ground_[c] = zmin_[c];
      queue_[tail++] = static_cast<std::int32_t>(c);
    }
    scratch_[c] = zmin_[c];
  }
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (head < tail) {
    const int c = queue_[head++];
    const int cx = c % n_, cy = c / n_;
    const float gz = cell_ground_[static_cast<std::size_t>(c)];
    for (int j = 0; j < 8; ++j) {
      const int nx = cx + kDx[j], ny = cy + kDy[j];
      if (nx < 0 || ny < 0 || nx >= n_ || ny >= n_) continue;
      const auto nc = static_cast<std::size_t>(ny * n_ + nx);
      if (reached_[nc] != 0 || count_[nc] == 0) continue;
      const float lim = j < 4 ? step : step * 1.41421356F;
      if (std::abs(zmin_[nc] - gz) > lim) continue;
      // ground_rise_m: the lower cone of the growth path (scratch_, free until the fill
      // below): a seed's is its lowest point, a grown cell's the lower of its own lowest point
      // and the parent's cone raised by slope * step length. A grade under the slope keeps the
      // cone at the cell; a verge climbed faster in small steps leaves it behind, and a cell
      // more than rise above it is not ground-reached (it takes the filled ground below).
      if (rise > 0.0F) {
        const float cone = scratch_[static_cast<std::size_t>(c)] + (j < 4 ? cone_step : cone_step * 1.41421356F);
        if (zmin_[nc] - cone > rise) continue;
        scratch_[nc] = std::min(cone, zmin_[nc]);
      }
      reached_[nc] = 1;
      cell_ground_[nc] = zmin_[nc];
      queue_[tail++] = static_cast<std::int32_t>(nc);
    }
  }
  // mean of the reached ground within 3 cells: separable box sums of value and count
  constexpr int kR = 3;
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      float sum = 0.0F, cnt = 0.0F;
      for (int j = std::max(0, ix - kR); j <= std::min(n_ - 1, ix + kR); ++j) {
        const auto cj = static_cast<std::size_t>(iy * n_ + j);
        if (reached_[cj] != 0) {
          sum += cell_ground_[cj];
          cnt += 1.0F;
        }
      }
      scratch_[static_cast<std::size_t>(iy * n_ + ix)] = sum;
      dist2_[static_cast<std::size_t>(iy * n_ + ix)] = cnt;
    }
  }
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      const auto c = static_cast<std::size_t>(iy * n_ + ix);
      if (reached_[c] != 0) continue;
      float sum = 0.0F, cnt = 0.0F;
      for (int j = std::max(0, iy - kR); j <= std::min(n_ - 1, iy + kR); ++j) {
        sum += scratch_[static_cast<std::size_t>(j * n_ + ix)];
        cnt += dist2_[static_cast<std::size_t>(j * n_ + ix)];
      }
      cell_ground_[c] = cnt > 0.0F ? sum / cnt : ground_[c];
    }
  }
}

void TerrainClassifier::compute_features(std::span<const Point> points) {
  bin(points);
  scanlines(points, true);
  ring_slopes(points, true);
  features();
}

void TerrainClassifier::build_problem() {
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  const int k = model_.num_features;
  // Squared distance (in cells) to the nearest cell holding points, exact within the fill
  // radius: a row pass then a column pass (separable Euclidean distance, capped).
  const int r = static_cast<int>(std::floor(config_.fill_radius_m / config_.geometry.cell_m));
  const float big = static_cast<float>((r + 1) * (r + 1)) + 1.0F;
  for (int iy = 0; iy < n_; ++iy) {
    for (int ix = 0; ix < n_; ++ix) {
      float best = big;
      const int a = std::max(0, ix - r), b = std::min(n_ - 1, ix + r);
      for (int j = a; j <= b; ++j) {
        if (count_[static_cast<std::size_t>(iy * n_ + j)] > 0) {
          const auto d = static_cast<float>(j - ix);
          best = std::min(best, d * d);
        }
      }
      scratch_[static_cast<std::size_t>(iy * n_ + ix)] = best;
    }
  }
  for (int iy = 0; iy < n_; ++iy) {
    const int a = std::max(0, iy - r), b = std::min(n_ - 1, iy + r);
    for (int ix = 0; ix < n_; ++ix) {
      float best = big;
      for (int j = a; j <= b; ++j) {
        const auto d = static_cast<float>(j - iy);
        best = std::min(best, scratch_[static_cast<std::size_t>(j * n_ + ix)] + d * d);
      }
      dist2_[static_cast<std::size_t>(iy * n_ + ix)] = best;
    }
  }
  const float r2 = static_cast<float>(config_.fill_radius_m / config_.geometry.cell_m);
  const float limit = r2 * r2;
  // The blind zone, in cells from the grid's centre (the sensor): cell (ix, iy) has its
  // centre (ix + 0.5 - n/2, iy + 0.5 - n/2) cells from it.
  const float blind = static_cast<float>(config_.blind_radius_m / config_.geometry.cell_m);
  const float blind2 = blind * blind;
  const float half = 0.5F * static_cast<float>(n_);
  const int n = n_;
  auto in_blind_zone = [blind2, half, n](std::size_t c) {
    const float dx = static_cast<float>(static_cast<int>(c) % n) + 0.5F - half;
    const float dy = static_cast<float>(static_cast<int>(c) / n) + 0.5F - half;
    return dx * dx + dy * dy < blind2;
  };
  // A scan in another sensor's intensity units lacks the intensity features for a reason of
  // the scan: left out of E_f (NaN) in every cell, in either mode.
  const bool drop_intensity = stats_.intensity_features_dropped;
  auto dropped = [&](int j) { return drop_intensity && is_intensity_feature(model_.features[static_cast<std::size_t>(j)]); };
  // Marginalised: a scan without scan lines (no stride) lacks those features for a reason of
  // the scan, not of the cell, which says nothing about the label: no unmeasured-rate term.
  if (config_.marginalise_unmeasured) {
    for (int j = 0; j < k; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      const bool scan_lacks = (!has_scan_lines() && is_scanline_feature(model_.features[ju])) || dropped(j);
      for (std::size_t l = 0; l < kNumTerrain; ++l) {
        problem_.model.unmeasured[l][ju] = scan_lacks ? 0.0F : model_.gaussians.unmeasured[l][ju];
      }
    }
  }
  const bool carry = !problem_.carried.empty();
  const bool trails = !problem_.trail_prior.empty();
  int data = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    if (count_[c] >= config_.min_points) {
      problem_.state[c] = mrf::CellState::Data;
      ++data;
      const float* f = all_features_.data() + c * kNumFeatureKinds;
      for (int j = 0; j < k; ++j) {
        const Feature kind = model_.features[static_cast<std::size_t>(j)];
        problem_.features[c * static_cast<std::size_t>(k) + static_cast<std::size_t>(j)] =
            dropped(j)                                   ? kNaN
            : feature_measured(static_cast<int>(c), kind) ? f[static_cast<int>(kind)]
            : config_.marginalise_unmeasured             ? kNaN
                                                         : neutral_[static_cast<std::size_t>(j)];
      }
    } else if (count_[c] > 0 || (dist2_[c] <= limit && !in_blind_zone(c)) ||
               (carry && problem_.carried[c] != Terrain::Unknown) ||
               (trails && problem_.trail_prior[c] >= 1.0F)) {
      // a cell a moving object drove or walked over (I >= 1: a trail, or predictions adding
      // up to one) is ground the MRF decides on, with or without data (thesis Figure 6.1:
      // the road behind the bush)
      problem_.state[c] = mrf::CellState::NoData;
    } else {
      problem_.state[c] = mrf::CellState::Fixed;
    }
  }
  stats_.data_cells = data;
}

TerrainClassifier::GroundVotes TerrainClassifier::ground_votes(int c, int radius) const {
  const int cx = c % n_, cy = c / n_;
  GroundVotes v;
  for (int y = std::max(0, cy - radius); y <= std::min(n_ - 1, cy + radius); ++y) {
    for (int x = std::max(0, cx - radius); x <= std::min(n_ - 1, cx + radius); ++x) {
      const Terrain t = grid_.labels[static_cast<std::size_t>(y * n_ + x)];
      v.street += t == Terrain::Street ? 1 : 0;
      v.rough += t == Terrain::Rough ? 1 : 0;
    }
  }
  return v;
}

void TerrainClassifier::label_points(std::span<const Point> points, std::span<std::uint8_t> out) {
  (void)points;
  std::fill(out.begin(), out.end(), static_cast<std::uint8_t>(Terrain::Unknown));
  const float thr = static_cast<float>(config_.point_ground_m);
  const float plane_mad = static_cast<float>(config_.plane_ground_m);
  const float obstacle_thr = config_.point_obstacle_m > 0.0 ? static_cast<float>(config_.point_obstacle_m) : kInf;
  // The ground label of an Obstacle cell's area: the more frequent of Street / Rough among
  // the cells within 2, then 5 cells; the cell's own cheaper ground label when none is near.
  auto area_ground = [&](int c) {
    for (int rad : {2, 5}) {
      const GroundVotes v = ground_votes(c, rad);
      if (v.street + v.rough > 0) return v.street >= v.rough ? Terrain::Street : Terrain::Rough;
    }
    const auto cu = static_cast<std::size_t>(c);
    if (problem_.state[cu] == mrf::CellState::Data && energy_[cu * 3 + 1] < energy_[cu * 3]) {
      return Terrain::Rough;
    }
    return Terrain::Street;
  };
  // Whether an Obstacle cell's ground-level points take the area's ground label: at least
  // point_ground_neighbours of its 8 neighbours are Street / Rough.
  auto open_ground = [&](int c) {
    if (config_.point_ground_neighbours <= 0) return true;
    const GroundVotes v = ground_votes(c, 1);
    return v.street + v.rough >= config_.point_ground_neighbours;
  };
  // scratch_ caches the area label of Obstacle cells (as float codes; -1 = not computed,
  // 3 = Obstacle: the floor under a canopy keeps the cell's label)
  std::fill(scratch_.begin(), scratch_.end(), -1.0F);
  for (std::size_t i = 0; i < last_points_; ++i) {
    const int c = point_cell_[i];
    if (c < 0) continue;
    const auto cu = static_cast<std::size_t>(c);
    Terrain t = grid_.labels[cu];
    // Ground level: less than point_ground_m above the cell's ground elevation, or, in a
    // cell the ground surface reached whose points lie on a plane (a slope, an embankment:
    // mean deviation under plane_ground_m), less than point_ground_m above that plane.
    const float z = point_z_[3 * i + 2];
    bool ground_level = z - cell_ground_[cu] < thr;
    if (!ground_level && reached_[cu] != 0 && count_[cu] >= config_.shape_min_points &&
        absdev_[cu] < plane_mad * static_cast<float>(count_[cu])) {
      const auto& pl = plane_[cu];
      ground_level = z - (pl[0] + pl[1] * point_z_[3 * i] + pl[2] * point_z_[3 * i + 1]) < thr;
    }
    if (t == Terrain::Obstacle && ground_level) {
      if (scratch_[cu] < 0.0F) {
        scratch_[cu] = static_cast<float>(open_ground(c) ? area_ground(c) : Terrain::Obstacle);
      }
      t = static_cast<Terrain>(static_cast<int>(scratch_[cu]));
    } else if (t != Terrain::Obstacle && t != Terrain::Unknown && z - cell_ground_[cu] > obstacle_thr) {
      t = Terrain::Obstacle;  // a trunk or bush standing in a cell the grid calls ground
    }
    out[i] = static_cast<std::uint8_t>(t);
  }
}

void TerrainClassifier::flat_ground_cells() {
  const float lim = static_cast<float>(config_.flat_ground_m);
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  // Decided on the sampler's labels: scratch_ holds the new label (as a float code; -1 none),
  // so that a cell turned does not sway its neighbours' choice.
  std::fill(scratch_.begin(), scratch_.end(), -1.0F);
  for (std::size_t c = 0; c < cells; ++c) {
    if (problem_.state[c] != mrf::CellState::Data || grid_.labels[c] != Terrain::Obstacle ||
        reached_[c] == 0 || !(zmax_[c] - cell_ground_[c] < lim)) {
      continue;
    }
    const GroundVotes v = ground_votes(static_cast<int>(c), 1);
    const float* e = energy_.data() + c * 3;
    Terrain g = e[0] <= e[1] ? Terrain::Street : Terrain::Rough;
    if (v.street != v.rough) g = v.street > v.rough ? Terrain::Street : Terrain::Rough;
    scratch_[c] = static_cast<float>(g);
  }
  for (std::size_t c = 0; c < cells; ++c) {
    if (scratch_[c] >= 0.0F) grid_.labels[c] = static_cast<Terrain>(static_cast<int>(scratch_[c]));
  }
}

void TerrainClassifier::consensus(const mrf::Schedule& schedule) {
  // Each run anneals from the same start with its own random stream; a patch whose labels'
  // feature energies lie close freezes into whichever label its early, hot sweeps favour, so
  // one run's end state is one draw among them. The per-cell majority over the runs is the
  // labelling most of them agree on, in the spirit of the maximiser of the posterior marginals
  // (docs/terrain.md, "Consensus of runs"). A tie with the first run's label keeps it.
  std::copy(grid_.labels.begin(), grid_.labels.end(), run_start_.begin());
  std::fill(run_votes_.begin(), run_votes_.end(), std::array<std::uint8_t, static_cast<std::size_t>(kNumTerrain)>{});
  stats_.sweeps = 0;
  stats_.disputed_cells = 0;
  stats_.sampler_status = mrf::ProblemStatus::Ok;
  const std::size_t cells = run_start_.size();
  // Runs 1 .. runs-1 first and run 0 last, so that the grid still holds run 0's labels for
  // the tie rule below.
  for (int k = 1; k <= config_.runs; ++k) {
    const int r = k % config_.runs;
    if (k > 1) std::copy(run_start_.begin(), run_start_.end(), grid_.labels.begin());
    const mrf::SampleStats ss = sampler_->run(problem_, grid_.labels, schedule, run_seed(config_.seed, r));
    stats_.sweeps += ss.sweeps;
    stats_.sampler_threads = ss.threads;
    if (ss.status != mrf::ProblemStatus::Ok) {
      // the problem itself is refused (every run would be): grid left at the start labels
      stats_.sampler_status = ss.status;
      std::copy(run_start_.begin(), run_start_.end(), grid_.labels.begin());
      return;
    }
    for (std::size_t c = 0; c < cells; ++c) ++run_votes_[c][static_cast<std::size_t>(grid_.labels[c])];
  }
  const auto unanimous = static_cast<std::uint8_t>(config_.runs);
  for (std::size_t c = 0; c < cells; ++c) {
    const auto& v = run_votes_[c];
    Terrain best = grid_.labels[c];  // run 0's
    for (std::size_t l = 0; l < v.size(); ++l) {
      if (v[l] > v[static_cast<std::size_t>(best)]) best = static_cast<Terrain>(l);
    }
    if (v[static_cast<std::size_t>(best)] != unanimous) ++stats_.disputed_cells;
    grid_.labels[c] = best;
  }
}

void TerrainClassifier::record_trial(float mrf_ms) {
  const std::size_t k = static_cast<std::size_t>(pool_choice_.scans);
  const std::size_t i = static_cast<std::size_t>(trial_scans_);
  trial_ms_[i % 2 == 0 ? i / 2 : k + i / 2] = mrf_ms;
  if (++trial_scans_ < 2 * pool_choice_.scans) return;
  // Decided once, so sorting the trial's times in place costs nothing that matters.
  for (std::size_t path = 0; path < 2; ++path) {
    const auto first = trial_ms_.begin() + static_cast<std::ptrdiff_t>(path * k);
    std::sort(first, first + static_cast<std::ptrdiff_t>(k));
    pool_choice_.median_ms[path] = first[static_cast<std::ptrdiff_t>(k / 2)];
    // the 90th percentile: the smallest time at least 90 % of the scans did not exceed
    pool_choice_.p90_ms[path] = first[static_cast<std::ptrdiff_t>((9 * k + 9) / 10 - 1)];
  }
  const bool pool = pool_choice_.p90_ms[1] < pool_choice_.p90_ms[0];
  pool_choice_.threads = pool ? pool_choice_.pool_threads : 1;
  pool_choice_.decided = true;
  sampler_->set_pool_min_cells(pool ? 0 : std::numeric_limits<int>::max());
  stats_.sampler_path_chosen = true;
}

void TerrainClassifier::on_sampler_threads(const std::function<void(int)>& fn) {
  sampler_->on_worker_threads(fn);
}

void TerrainClassifier::set_carried(std::span<const Terrain> carried, float weight) {
  if (carried.size() != static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_)) {
    throw std::invalid_argument("carried labels: " + std::to_string(carried.size()) +
                                " codes for a grid of " + std::to_string(n_ * n_) + " cells");
  }
  if (!std::isfinite(weight) || weight < 0.0F) {
    throw std::invalid_argument("carried labels: the weight must be finite and >= 0");
  }
  problem_.carried.assign(carried.begin(), carried.end());  // capacity reserved: no allocation
  problem_.carry_weight = weight;
  carry_pending_ = true;
}

void TerrainClassifier::set_trail_prior(std::span<const float> prior) {
  if (prior.size() != static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_)) {
    throw std::invalid_argument("trail prior: " + std::to_string(prior.size()) + " values for a grid of " +
                                std::to_string(n_ * n_) + " cells");
  }
  for (const float v : prior) {
    if (!std::isfinite(v) || v < 0.0F) throw std::invalid_argument("trail prior: values must be finite and >= 0");
  }
  problem_.trail_prior.assign(prior.begin(), prior.end());  // capacity reserved: no allocation
  prior_pending_ = true;
}

const ScanStats& TerrainClassifier::classify(std::span<const Point> points,
                                             std::span<std::uint8_t> point_labels,
                                             const std::function<void()>* before_problem) {
  if (point_labels.size() != points.size()) {
    throw std::invalid_argument("point_labels must hold one byte per input point");
  }
  const double cpu0 = cpu_now_ms();
  const auto t0 = std::chrono::steady_clock::now();
  auto t = t0;
  auto lap = [&t](double& into) {
    const auto now = std::chrono::steady_clock::now();
    into = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
  };
  bin(points);
  scanlines(points, uses_scan_lines_);
  ring_slopes(points, uses_ring_slope_);
  lap(stats_.times.bin_ms);
  features();
  lap(stats_.times.features_ms);
  if (before_problem != nullptr && *before_problem) (*before_problem)();
  if (!carry_pending_) problem_.carried.clear();  // set_carried() holds for one scan
  carry_pending_ = false;
  if (!prior_pending_) problem_.trail_prior.clear();  // so does set_trail_prior()
  prior_pending_ = false;
  const bool trying = pool_choice_.trial && !pool_choice_.decided;
  // trial scans alternate: even ones on the calling thread alone, odd ones on the pool
  if (trying) sampler_->set_pool_min_cells(trial_scans_ % 2 == 0 ? std::numeric_limits<int>::max() : 0);
  build_problem();
  feature_energies(problem_, energy_);
  // Start: Data cells at their cheapest label, others at the most frequent label of their
  // Data neighbours (Street when none).
  const auto cells = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  for (std::size_t c = 0; c < cells; ++c) {
    if (problem_.state[c] == mrf::CellState::Data) {
      const float* e = energy_.data() + c * 3;
      const int best = e[0] <= e[1] ? (e[0] <= e[2] ? 0 : 2) : (e[1] <= e[2] ? 1 : 2);
      grid_.labels[c] = mrf::kSampledLabels[static_cast<std::size_t>(best)];
    }
  }
  for (std::size_t c = 0; c < cells; ++c) {
    if (problem_.state[c] != mrf::CellState::NoData) continue;
    if (!problem_.carried.empty() && problem_.carried[c] != Terrain::Unknown) {
      grid_.labels[c] = problem_.carried[c];  // what was seen here before
      continue;
    }
    int votes[kNumTerrain] = {0, 0, 0, 0};
    const int cx = static_cast<int>(c) % n_, cy = static_cast<int>(c) / n_;
    for (int y = std::max(0, cy - 1); y <= std::min(n_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(n_ - 1, cx + 1); ++x) {
        const auto cn = static_cast<std::size_t>(y * n_ + x);
        if (problem_.state[cn] == mrf::CellState::Data) ++votes[static_cast<int>(grid_.labels[cn])];
      }
    }
    Terrain best = Terrain::Street;
    for (Terrain l : mrf::kSampledLabels) {
      if (votes[static_cast<int>(l)] > votes[static_cast<int>(best)]) best = l;
    }
    grid_.labels[c] = best;
  }
  lap(stats_.times.problem_ms);
  // The labels above are the starting point (warm start); the sampler anneals from there.
  mrf::Schedule schedule = config_.schedule;
  schedule.warm_start = true;
  if (config_.runs == 1) {
    const mrf::SampleStats ss = sampler_->run(problem_, grid_.labels, schedule, config_.seed);
    stats_.sweeps = ss.sweeps;
    stats_.sampler_threads = ss.threads;
    stats_.disputed_cells = 0;
    stats_.sampler_status = ss.status;
  } else {
    consensus(schedule);
  }
  if (config_.flat_ground_m > 0.0) flat_ground_cells();
  if (config_.cell_obstacle_m > 0.0) {
    // A cell needs cell_obstacle_min_points points that high. With 2 or more, one return in the
    // air above an open road (a bird, a spurious echo) does not make an Obstacle cell, while a
    // post still gives several lasers' returns. The shipped configurations keep 1 (the cell's
    // highest point decides, no pass over the points): the labelled scans count such lone
    // returns as obstacles (SemanticKITTI 04/000003 has one 1.9 m above its lane, labelled a
    // moving car), and requiring 2 lowers the held-out Obstacle recall.
    const float lim = static_cast<float>(config_.cell_obstacle_m);
    const int need = std::max(1, config_.cell_obstacle_min_points);
    if (need > 1) {
      std::fill(scratch_.begin(), scratch_.end(), 0.0F);
      for (std::size_t i = 0; i < last_points_; ++i) {
        const int c = point_cell_[i];
        if (c < 0) continue;
        const auto cu = static_cast<std::size_t>(c);
        if (point_z_[3 * i + 2] - cell_ground_[cu] > lim) scratch_[cu] += 1.0F;
      }
    }
    for (std::size_t c = 0; c < cells; ++c) {
      const bool high = need > 1 ? scratch_[c] >= static_cast<float>(need)
                                 : zmax_[c] - cell_ground_[c] > lim;
      if (problem_.state[c] == mrf::CellState::Data && high) grid_.labels[c] = Terrain::Obstacle;
    }
  }
  if (config_.edge_obstacle_m > 0.0) {
    // Edge cells: decided on the labels after the cell rule (reached_ marks the cells
    // turned, so that the rule does not creep outwards cell by cell).
    const float lim = static_cast<float>(config_.edge_obstacle_m);
    for (std::size_t c = 0; c < cells; ++c) {
      scratch_[c] = 0.0F;
      const Terrain own = grid_.labels[c];
      if (problem_.state[c] != mrf::CellState::Data || (own != Terrain::Street && own != Terrain::Rough) ||
          !(zmax_[c] - cell_ground_[c] > lim)) {
        continue;
      }
      const int cx = static_cast<int>(c) % n_, cy = static_cast<int>(c) / n_;
      bool next_to_obstacle = false;
      for (int y = std::max(0, cy - 1); y <= std::min(n_ - 1, cy + 1) && !next_to_obstacle; ++y) {
        for (int x = std::max(0, cx - 1); x <= std::min(n_ - 1, cx + 1); ++x) {
          if (grid_.labels[static_cast<std::size_t>(y * n_ + x)] == Terrain::Obstacle) {
            next_to_obstacle = true;
            break;
          }
        }
      }
      scratch_[c] = next_to_obstacle ? 1.0F : 0.0F;
    }
    for (std::size_t c = 0; c < cells; ++c) {
      if (scratch_[c] > 0.0F) grid_.labels[c] = Terrain::Obstacle;
    }
  }
  lap(stats_.times.mrf_ms);
  stats_.sampler_path_chosen = false;
  // a scan the sampler did not run on (no problem, or one it refused) times nothing
  if (trying && stats_.sweeps > 0 && stats_.sampler_status == mrf::ProblemStatus::Ok) {
    record_trial(static_cast<float>(stats_.times.mrf_ms));
  }
  label_points(points, point_labels);
  lap(stats_.times.points_ms);
  stats_.times.total_ms = ms_since(t0);
  stats_.times.cpu_ms = cpu_now_ms() - cpu0;
  return stats_;
}

}  // namespace terraind::terrain
