// The terrain classifier (thesis 4.3-4.4): points -> levelled grid -> per-cell features ->
// MRF (eq. 4.3-4.5) -> labelled grid and per-point labels. Everything is allocated at
// construction; classify() allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "terraind/pipeline/mrf/energy.hpp"
#include "terraind/pipeline/mrf/problem.hpp"
#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/self_filter.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/features.hpp"

namespace terraind::mrf {
class Sampler;
}

namespace terraind::terrain {

using terraind::SelfFilterBox;

/// features.intensity_mismatch (docs/terrain.md, "Intensity in other units").
enum class IntensityMismatch : std::uint8_t {
  /// Classified without the model's intensity features: they are left out of its feature
  /// energy, as the features a scan lacks are, instead of reading every cell as far from
  /// every label.
  Drop,
  /// Classified with them as they are.
  Keep,
  /// The scan's intensities are multiplied by Model::intensity_scan_mean / its own mean, so
  /// that its mean is that of the training scans (a linear change of units undone); a model
  /// that does not know its training mean drops them instead.
  Rescale,
};

struct ClassifierConfig {
  GridGeometry geometry;            ///< grid.size_m / grid.cell_m
  double mount_roll_deg = 0.0;      ///< the grid is levelled with the mounting roll and pitch
  double mount_pitch_deg = 0.0;
  SelfFilterBox self_filter;        ///< lidar.self_filter: the vehicle's own returns (off by default)
  /// Input intensities are multiplied by this before any feature sees them: the model's
  /// intensity features are in the units of its training scans (0-1 in KITTI's files, 0-255
  /// from the Velodyne decoder).
  double intensity_scale = 1.0;
  /// What becomes of a scan whose mean intensity lies outside the model's intensity range
  /// (ScanStats::intensity_out_of_model_range: another sensor's units).
  IntensityMismatch intensity_mismatch = IntensityMismatch::Rescale;
  /// Rescale: the factor is Model::intensity_scan_mean over the mean intensity of all points of
  /// the last this many rescaled scans, this one included (1: each scan's own mean). Units do
  /// not change from scan to scan, scenes do: over many scans the factor undoes the units and
  /// keeps a scene's brightness, which the scan's own mean normalises away.
  int intensity_rescale_scans = 100;
  int min_points = 1;               ///< a cell with fewer points has no features
  /// Cells with fewer points than this have no reliable shape (roughness, height difference):
  /// those two features take the model's least informative value (neutral_value) and are not
  /// trained on; the height and intensity features are used as measured.
  int shape_min_points = 3;
  /// An unmeasured feature (a shape feature below shape_min_points, a scan-line feature
  /// without pairs) is left out of E_f (NaN in the problem: the model marginalised over it,
  /// plus the model's unmeasured-rate term); false (default): it takes the least informative
  /// value instead (neutral_value), which measured better on the data at hand.
  bool marginalise_unmeasured = false;
  double ground_radius_m = 3.0;     ///< local ground: lowest point within this radius
  /// Ground seeds: cells whose lowest point lies within this of the local ground.
  double ground_seed_m = 0.1;
  /// The ground grows from the seeds to neighbouring cells whose lowest point differs by at
  /// most this much per cell (diagonals sqrt(2) times).
  double ground_step_m = 0.2;
  /// ... and whose lowest point lies at most this far above the path's lower cone: the lowest
  /// of (lowest point of a cell on the growth path + ground_rise_slope * distance along the
  /// path). Slopes below ground_rise_slope are followed without limit, a verge of low
  /// vegetation or a guardrail rising faster is climbed at most this high (0 disables; seeds
  /// are not limited).
  double ground_rise_m = 0.0;
  double ground_rise_slope = 0.1;
  /// Per-point output: points of an Obstacle cell lower than this above the cell's ground are
  /// ground points and take the ground label of the area.
  double point_ground_m = 0.2;
  /// ... or less than point_ground_m above the cell's fitted plane when the cell was reached by
  /// the ground surface and its points deviate from that plane by less than this on average
  /// (sloped ground; 0 disables).
  double plane_ground_m = 0.03;
  /// ... and only where at least this many of the Obstacle cell's 8 neighbours are Street or
  /// Rough in the grid: a car or a wall stands on open ground, the floor under a canopy (trees
  /// all around) stays Obstacle (0: always).
  int point_ground_neighbours = 0;
  /// Points of a Street or Rough cell more than this above the cell's ground are Obstacle
  /// points (0 disables).
  double point_obstacle_m = 0.0;
  /// A cell whose highest point lies more than this above the cell's ground is Obstacle after
  /// the MRF, whatever its features (0 disables).
  double cell_obstacle_m = 0.0;
  /// ... and holds at least this many points that high (more than 1: a lone return in the air
  /// is taken for noise).
  int cell_obstacle_min_points = 1;
  /// A Street / Rough cell next to an Obstacle cell (8-neighbourhood, after the cell rule)
  /// whose highest point lies more than this above its ground is Obstacle: the edge cell of a
  /// car, a wall or a hedge holding part of it (0 disables).
  double edge_obstacle_m = 0.0;
  /// An Obstacle cell (after the MRF, before the cell and edge rules) that the ground surface
  /// reached and whose highest point lies less than this above its ground is ground: the more
  /// frequent of Street / Rough among its 8 neighbours, on a tie its own cheaper one. Flat
  /// cells at ground level next to a wall or a car take Obstacle from the neighbourhood term;
  /// the robot can drive there, and they hold no obstacle (0 disables).
  double flat_ground_m = 0.0;
  double fill_radius_m = 2.0;       ///< no-data cells within this of data are sampled
  /// No-data cells whose centre lies closer than this to the sensor stay Unknown whatever
  /// their neighbours: the lidar's blind zone (no beam reaches the ground there), which is not
  /// a gap between observations; filling it would let an obstacle seen beside the vehicle
  /// spread over the ground the vehicle stands on (0 disables).
  double blind_radius_m = 0.0;
  float alpha = 0.4F;               ///< eq. 4.5
  float beta = 0.8F;                ///< eq. 4.3, 4-neighbours; diagonals beta / sqrt(2)
  /// Per-label offsets of the feature energy (Street, Rough, Obstacle; mrf::FeatureModel::bias):
  /// shift the decision between labels whose Gaussians overlap.
  std::array<float, 3> label_bias{0.0F, 0.0F, 0.0F};
  mrf::Schedule schedule;
  std::string sampler = "production";  ///< basic | feature | multicore | production (mrf/sampler.hpp)
  int threads = 2;                  ///< sampler threads (multicore, production)
  int pool_min_cells = 4096;        ///< production: smaller grids on one thread (mrf::SamplerConfig)
  /// Production with a pool of 2 or more threads: 0, the path pool_min_cells gives; K > 0, the
  /// first 2K scans the sampler ran on alternate between the calling thread alone and the
  /// pool, and from then on the path whose MRF stage had the lower 90th percentile of wall
  /// time over its K scans is kept for this grid (pool_min_cells no longer used). The labels
  /// are the same on either path; only the time differs (PoolChoice).
  int pool_choose_scans = 0;
  std::uint64_t seed = 1;
  /// Independent annealing runs per scan (1..kMaxRuns). With more than one, each cell takes
  /// the label most of the runs gave it (ties: the first run's), the consensus of the runs
  /// instead of one run's end state; run r anneals with run_seed(seed, r) from the same start.
  /// 1 is the thesis' single run.
  int runs = 1;
  std::size_t max_points = 1U << 19;  ///< points per scan the buffers hold (more are dropped)
};

/// Highest intensity a return may have, in the sensor's units before intensity_scale
/// (ScanStats::bad_intensity): 16-bit reflectivities are the largest any sensor reports.
inline constexpr float kMaxIntensity = 1e6F;

/// The intensity rescale factor's range (IntensityMismatch::Rescale): a scan whose own factor
/// lies outside it (a mean intensity of 1e-40 gives 1e39, which a float does not hold) has no
/// intensities to speak of, and is treated as one whose intensities are all 0: its intensity
/// features are dropped and it does not enter the window.
inline constexpr double kMinIntensityRescale = 1e-6;
inline constexpr double kMaxIntensityRescale = 1e6;

/// Most annealing runs per scan (ClassifierConfig::runs).
inline constexpr int kMaxRuns = 31;

/// Most scans the intensity rescale factor is taken over (ClassifierConfig::intensity_rescale_scans).
inline constexpr int kMaxRescaleScans = 10000;

/// Most trial scans per path (ClassifierConfig::pool_choose_scans).
inline constexpr int kMaxPoolChooseScans = 1000;

/// ClassifierConfig::pool_choose_scans: the trial of the two sampler paths and its outcome.
struct PoolChoice {
  bool trial = false;    ///< configured, with the production sampler and a pool of 2 or more
  bool decided = false;  ///< ... and over: threads is the path kept
  int threads = 0;       ///< 1 (the calling thread alone) or the pool's size
  int pool_threads = 0;  ///< the pool's size
  int scans = 0;         ///< trial scans per path
  /// MRF stage wall time (ScanStats::times.mrf_ms) over each path's scans: [0] the calling
  /// thread alone, [1] the pool.
  std::array<float, 2> median_ms{0.0F, 0.0F};
  std::array<float, 2> p90_ms{0.0F, 0.0F};
};

/// The sampler seed of annealing run `run` (0-based) of a scan: run 0 keeps the configured
/// seed, so one run is the single-run classifier; the others step by the 64-bit golden ratio.
constexpr std::uint64_t run_seed(std::uint64_t seed, int run) {
  return seed + static_cast<std::uint64_t>(run) * std::uint64_t{0x9E3779B97F4A7C15};
}

/// Wall and CPU time per stage of one scan (milliseconds).
struct StageTimes {
  double bin_ms = 0.0;       ///< levelling and binning
  double features_ms = 0.0;  ///< per-cell features, local ground
  double problem_ms = 0.0;   ///< MRF problem (cell states, fill radius)
  double mrf_ms = 0.0;       ///< Gibbs sampler
  double points_ms = 0.0;    ///< per-point labels
  double total_ms = 0.0;
  double cpu_ms = 0.0;       ///< process CPU time over the scan (all threads, sampler workers included)
};

struct ScanStats {
  std::size_t points = 0;          ///< input points
  std::size_t in_grid = 0;         ///< valid points inside the grid
  std::size_t no_return = 0;       ///< (0, 0, 0) or non-finite points (no return)
  std::size_t dropped = 0;         ///< beyond max_points (labelled Unknown)
  std::size_t self_filtered = 0;   ///< inside the self-filter box (the vehicle; labelled Unknown)
  /// A return (finite coordinates) whose intensity is not a number in [0, kMaxIntensity]: a
  /// corrupt point, left out of the grid and labelled Unknown (one NaN would otherwise make
  /// every sum it enters NaN, one 1e38 overflow them).
  std::size_t bad_intensity = 0;
  /// A return (finite coordinates) farther than kMaxReturnRangeM from the sensor along an axis:
  /// no lidar measures that far, a corrupt point; left out and labelled Unknown (one would make
  /// its cell's height sums overflow).
  std::size_t beyond_range = 0;
  int data_cells = 0;
  int sweeps = 0;                   ///< sampler sweeps run, summed over the runs (ClassifierConfig::runs)
  int sampler_threads = 0;          ///< threads the sampler ran on (mrf::SampleStats::threads)
  /// This scan ended the trial of ClassifierConfig::pool_choose_scans (TerrainClassifier::pool_choice()).
  bool sampler_path_chosen = false;
  /// Cells the annealing runs did not all give the same label (runs > 1; 0 with one run): how
  /// much of the labelling the random stream, not the data, decides.
  int disputed_cells = 0;
  mrf::ProblemStatus sampler_status = mrf::ProblemStatus::Ok;  ///< not Ok: grid left at the start labels
  /// Mean intensity of the scan's binned points (after intensity_scale); NaN without points.
  float mean_intensity = std::numeric_limits<float>::quiet_NaN();
  /// The model uses an intensity feature and mean_intensity lies outside every label's
  /// mean +- 4 sd of it, or below a quarter of the lowest label mean: the scan's intensities
  /// are not in the model's units (a sensor or scale the model was not trained for), and its
  /// intensity energies mean nothing.
  bool intensity_out_of_model_range = false;
  /// ... and its intensity features were left out of the feature energy
  /// (ClassifierConfig::intensity_mismatch Drop, or Rescale without a training mean).
  bool intensity_features_dropped = false;
  /// ... or its intensities were multiplied by this (IntensityMismatch::Rescale; 1 otherwise).
  float intensity_rescale = 1.0F;
  /// ... the model's training mean over the mean of this many rescaled scans' points, this one
  /// included (ClassifierConfig::intensity_rescale_scans at most; 0 when not rescaled).
  int intensity_rescale_scans = 0;
  StageTimes times;
};

class TerrainClassifier {
 public:
  /// Throws std::invalid_argument for an inconsistent configuration or model.
  TerrainClassifier(const ClassifierConfig& config, const Model& model);
  ~TerrainClassifier();
  TerrainClassifier(const TerrainClassifier&) = delete;
  TerrainClassifier& operator=(const TerrainClassifier&) = delete;

  /// Bins and computes the per-cell features only (training uses this).
  void compute_features(std::span<const Point> points);

  /// Classifies one scan. `point_labels` receives one code per input point (its size must
  /// be points.size(); points beyond max_points get Unknown). `before_problem`, when given,
  /// is called once the features are computed and before the MRF problem is built: the place
  /// to wait for work done beside the binning (the egomotion) and to set_carried().
  const ScanStats& classify(std::span<const Point> points, std::span<std::uint8_t> point_labels,
                            const std::function<void()>* before_problem = nullptr);

  /// Labels carried over from earlier scans for the next classify() only (thesis 4.5;
  /// egomotion::LabelMemory::carried, one code per cell of this grid, Unknown: none) and the
  /// weight of the carry-over term (mrf::Problem::carry_weight). A cell without data in that
  /// scan that carries a label is sampled with the term, also beyond the fill radius and in
  /// the blind zone, and starts from its carried label. Throws std::invalid_argument for a
  /// wrong size or a weight that is not finite and >= 0.
  void set_carried(std::span<const Terrain> carried, float weight);

  /// The trails and predictions of moving objects for the next classify() only (thesis 6.2:
  /// I of eq. 6.7 per cell, tracking::Tracker::trail_prior; mrf::Problem::trail_prior). A cell
  /// without data whose value reaches 1 (a trail covers it) is sampled, also beyond the fill
  /// radius. Call it from
  /// before_problem, or before classify(). Throws std::invalid_argument for a wrong size or a
  /// value that is not finite and >= 0.
  void set_trail_prior(std::span<const float> prior);

  [[nodiscard]] const LabelGrid& grid() const { return grid_; }
  [[nodiscard]] const ScanStats& stats() const { return stats_; }
  /// fn(index) once on each worker thread of the sampler (mrf::Sampler::on_worker_threads).
  void on_sampler_threads(const std::function<void(int)>& fn);
  /// Points removed by the self-filter box over all scans since construction.
  [[nodiscard]] std::uint64_t self_filtered_total() const { return self_filtered_total_; }
  [[nodiscard]] const ClassifierConfig& config() const { return config_; }
  /// The trial of the two sampler paths (ClassifierConfig::pool_choose_scans).
  [[nodiscard]] const PoolChoice& pool_choice() const { return pool_choice_; }
  [[nodiscard]] const Model& model() const { return model_; }
  [[nodiscard]] const mrf::Problem& problem() const { return problem_; }

  /// After compute_features/classify: the cell of each input point (-1: outside the grid, no
  /// return or dropped).
  [[nodiscard]] std::span<const std::int32_t> point_cells() const {
    return {point_cell_.data(), last_points_};
  }
  /// After compute_features/classify: input point i in the levelled grid frame (valid where
  /// point_cells()[i] >= 0).
  void point_levelled(std::size_t i, float& x, float& y, float& z) const {
    const int c = point_cell_[i];
    const float cell = static_cast<float>(config_.geometry.cell_m);
    const float origin = static_cast<float>(config_.geometry.origin_m());
    x = origin + (static_cast<float>(c % n_) + 0.5F) * cell + point_z_[3 * i];
    y = origin + (static_cast<float>(c / n_) + 0.5F) * cell + point_z_[3 * i + 1];
    z = point_z_[3 * i + 2];
  }
  /// The ground elevation of a cell (levelled z) that the per-point rule measures heights from
  /// (docs/terrain.md, "Ground elevation"); +inf where no ground was found near it.
  [[nodiscard]] float cell_ground(int cell) const { return cell_ground_[static_cast<std::size_t>(cell)]; }
  /// Number of points in a cell, and whether it has features.
  [[nodiscard]] int cell_count(int cell) const { return count_[static_cast<std::size_t>(cell)]; }
  [[nodiscard]] bool has_features(int cell) const {
    return count_[static_cast<std::size_t>(cell)] >= config_.min_points;
  }
  /// Whether the grown ground surface reached the cell (docs/terrain.md, "Ground elevation").
  [[nodiscard]] bool ground_reached(int cell) const { return reached_[static_cast<std::size_t>(cell)] != 0; }
  /// Whether feature kind `f` of a cell with features was measured (not imputed).
  [[nodiscard]] bool feature_measured(int cell, Feature f) const {
    const auto c = static_cast<std::size_t>(cell);
    if (f == Feature::ScanlineRoughness) return scan_n_[c] >= 2.0F;
    if (f == Feature::AreaScanline) return area_[c][6] >= 3.0F;
    if (f == Feature::RingSlope) return ring_n_[c] >= 1.0F;
    return !is_shape_feature(f) || count_[c] >= config_.shape_min_points;
  }
  /// Index stride between a point and the same laser's next return in the last scan (0: no
  /// stride; the scan lines may still follow the lasers, has_scan_lines()).
  [[nodiscard]] int scanline_stride() const { return stride_; }
  /// Whether the last scan's scan lines followed the points' laser indices (points decoded
  /// from packets: no fixed stride, as zero returns are dropped) instead of a stride.
  [[nodiscard]] bool scanlines_by_laser() const { return by_laser_; }
  /// Whether the last scan had scan lines at all (a stride or laser indices): without them
  /// the scan-line features and the ring slope are unmeasured in every cell.
  [[nodiscard]] bool has_scan_lines() const { return stride_ != 0 || by_laser_; }
  /// Rings (lasers) found in the last scan's point order for the ring slope (0: none).
  [[nodiscard]] int ring_count() const { return rings_; }
  static bool is_shape_feature(Feature f) {
    return f == Feature::Roughness || f == Feature::HeightDifference;
  }
  static bool is_scanline_feature(Feature f) {
    return f == Feature::ScanlineRoughness || f == Feature::AreaScanline || f == Feature::RingSlope;
  }
  /// Features in the sensor's intensity units (the intensity range check, intensity_mismatch).
  static bool is_intensity_feature(Feature f) { return f == Feature::Intensity || f == Feature::AreaIntensity; }
  /// The value of model feature k that tells the labels apart least: the f minimising
  /// max_l E_l(f) - min_l E_l(f) of eq. 4.4 (used for unmeasured features).
  [[nodiscard]] float neutral_value(int k) const { return neutral_[static_cast<std::size_t>(k)]; }
  /// All feature kinds of a cell (index by Feature), valid where has_features().
  [[nodiscard]] std::span<const float> all_features(int cell) const {
    return {all_features_.data() + static_cast<std::size_t>(cell) * kNumFeatureKinds,
            static_cast<std::size_t>(kNumFeatureKinds)};
  }

 private:
  void bin(std::span<const Point> points);
  void features();
  void ground_surface();
  void area_sums();
  /// Both clear their results first; with follow false that is all (the model needs none).
  void scanlines(std::span<const Point> points, bool follow);
  void ring_slopes(std::span<const Point> points, bool follow);
  void build_problem();
  void flat_ground_cells();
  /// runs > 1: anneals config_.runs times from grid_.labels and leaves their per-cell majority
  void consensus(const mrf::Schedule& schedule);
  /// pool_choose_scans: one trial scan's MRF stage time; decides after the last.
  void record_trial(float mrf_ms);
  /// Street and Rough cells of the grid's current labels in the (2 radius + 1)^2 square
  /// around cell c (c itself included).
  struct GroundVotes {
    int street = 0;
    int rough = 0;
  };
  [[nodiscard]] GroundVotes ground_votes(int c, int radius) const;
  void label_points(std::span<const Point> points, std::span<std::uint8_t> out);

  ClassifierConfig config_;
  Model model_;
  int n_ = 0;  // cells per side
  // levelling rotation (rows of R = Ry(pitch) * Rx(roll))
  std::array<float, 9> rot_{};

  std::size_t last_points_ = 0;
  std::vector<std::int32_t> point_cell_;
  std::vector<float> point_z_;  // levelled z of each binned point

  // per-cell accumulators (thesis 4.3.1: points binned once per scan)
  std::vector<int> count_;
  std::vector<float> zmin_, zmax_, isum_;
  std::vector<std::array<float, 9>> moments_;  // sx sy sz sxx sxy syy sxz syz szz (cell-centred)
  std::vector<std::array<float, 3>> plane_;    // a, b, c of z = a + b dx + c dy
  std::vector<float> absdev_;
  std::vector<float> ground_;      // local ground elevation (lowest point within the radius)
  std::vector<float> cell_ground_; // the cell's ground elevation for the per-point rule
  std::vector<std::uint8_t> reached_;
  // 5x5 sums: intensity, points, zmin, zmin^2, cells, scan-line sum, scan-line points
  std::vector<std::array<float, 7>> area_, area_row_;
  std::vector<float> scan_sum_, scan_n_;  // scan-line second differences per cell
  int stride_ = 0;
  bool by_laser_ = false;
  // ring slopes: the ring of each point, the rings' order by elevation, and (ring-major
  // scans) each ring's returns by azimuth bin
  static constexpr int kMaxRings = 128;
  static constexpr int kAzimuthBins = 4096;
  std::vector<std::int16_t> ring_of_, ring_bin_;  // per point: ring, azimuth bin (ring-major)
  std::vector<float> ring_range_;                 // per point: horizontal range
  std::vector<std::int32_t> ring_table_;
  std::array<std::int32_t, kMaxRings> ring_up_{};
  std::vector<float> ring_sum_, ring_n_;
  int rings_ = 0;
  // classify() follows the scan lines and finds the rings only for a model that needs them
  bool uses_scan_lines_ = false;
  bool uses_ring_slope_ = false;
  std::vector<std::int32_t> queue_;
  std::vector<float> scratch_;
  std::vector<float> all_features_;
  std::vector<float> dist2_;       // squared distance (cells^2) to the nearest cell with points

  std::array<float, mrf::kMaxFeatures> neutral_{};
  mrf::Problem problem_;
  float intensity_lo_ = -std::numeric_limits<float>::infinity();  ///< see ScanStats
  float intensity_hi_ = std::numeric_limits<float>::infinity();
  std::unique_ptr<mrf::Sampler> sampler_;
  // runs > 1: the start labels every run begins from and the votes per cell and label
  // (allocated only then)
  std::vector<Terrain> run_start_;
  std::vector<std::array<std::uint8_t, static_cast<std::size_t>(kNumTerrain)>> run_votes_;
  std::vector<float> energy_;      // precomputed alpha * E_f per cell and sampled label
  LabelGrid grid_;
  ScanStats stats_;
  std::uint64_t self_filtered_total_ = 0;
  /// Intensity sum and point count of the last intensity_rescale_scans rescaled scans (a ring,
  /// allocated once): the denominator of the rescale factor.
  std::vector<std::array<double, 2>> rescaled_scans_;
  std::size_t rescaled_next_ = 0;
  std::size_t rescaled_held_ = 0;
  /// pool_choose_scans: the trial's MRF stage times, the calling thread's in [0, K), the
  /// pool's in [K, 2K) (allocated once); trial_scans_ of them recorded so far.
  std::vector<float> trial_ms_;
  int trial_scans_ = 0;
  PoolChoice pool_choice_;
  bool carry_pending_ = false;  // set_carried() since the last classify()
  bool prior_pending_ = false;  // set_trail_prior() since the last classify()
};

}  // namespace terraind::terrain
