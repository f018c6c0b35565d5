// Scan-to-scan egomotion (thesis 4.5): each scan's virtual scan (virtual_scan.hpp) is
// registered with 2D ICP (icp2d.hpp) against the previous scan's, starting from the previous
// motion (constant velocity: the prediction of eq. 4.7 without IMU rates and odometry). What
// it returns moves the label memory (label_memory.hpp) into the new scan's grid.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/egomotion/virtual_scan.hpp"
#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/self_filter.hpp"

namespace terraind::egomotion {

struct ScanMatcherConfig {
  VirtualScanConfig virtual_scan;
  Icp2dConfig icp;
  /// The grid's levelling (lidar.mount roll and pitch): points are levelled before the
  /// virtual scan, as the classifier levels them before binning.
  double mount_roll_deg = 0.0;
  double mount_pitch_deg = 0.0;
  /// lidar.self_filter: the vehicle's own returns (a bonnet or roof rack in the virtual
  /// scan's height band) move with the vehicle and would hold the registration still.
  SelfFilterBox self_filter;
  /// A registered motion larger than this between two scans is not believed (a vehicle does
  /// not move 5 m or turn 20 deg in one revolution): the motion is lost.
  double max_step_m = 5.0;
  double max_step_deg = 20.0;
  /// ... nor one whose matched pairs lie further apart than this (RMS) after the last step,
  double max_rms_m = 0.3;
  /// ... nor one that matches fewer than this share of the smaller of the two virtual scans
  /// (consecutive SemanticKITTI and HDL-32E scans: 0.80-0.97; a registration locked onto the
  /// wrong place, as after a jump of 7 m, 0.27).
  double min_match_fraction = 0.5;
};

enum class MotionStatus : std::uint8_t {
  First,   ///< no previous scan (the first, or after reset()): no motion
  Ok,      ///< previous_from_current holds the registered motion
  Lost,    ///< registration failed or was not believed: the memory must be forgotten
};
const char* to_string(MotionStatus s);

struct MotionEstimate {
  MotionStatus status = MotionStatus::First;
  /// Maps a point of this scan's levelled frame into the previous scan's (where status Ok).
  Pose2d previous_from_current;
  Icp2dResult icp;             ///< the registration behind it (where a previous scan existed)
  bool external_guess = false; ///< the ICP started from the caller's guess (the EKF's)
  /// The scene did not fix the translation along one direction (Icp2dStatus::Unconstrained):
  /// along it the motion is the guess's; Ok only with a guess (the EKF's or the last motion).
  bool unconstrained = false;
  std::size_t scan_points = 0; ///< entries of this scan's virtual scan
};

/// Storage allocated at construction (points up to max_points); nothing allocates per scan.
class ScanMatcher {
 public:
  /// Throws std::invalid_argument for a configuration the virtual scan cannot use.
  ScanMatcher(const ScanMatcherConfig& config, std::size_t max_points);

  /// Registers this scan (sensor frame) against the previous one and keeps it as the next
  /// reference. The ICP starts from `guess` where one is given (the EKF's prediction of the
  /// motion, navigator.hpp), else from the previous scan pair's motion (constant velocity).
  const MotionEstimate& match(std::span<const Point> points, const Pose2d* guess = nullptr);
  /// Forgets the previous scan: the next match() is a First.
  void reset();

  [[nodiscard]] const MotionEstimate& last() const { return last_; }
  [[nodiscard]] std::uint64_t matched() const { return matched_; }
  [[nodiscard]] std::uint64_t lost() const { return lost_; }
  /// Of matched(), those along a guess in one direction (MotionEstimate::unconstrained).
  [[nodiscard]] std::uint64_t unconstrained() const { return unconstrained_; }
  [[nodiscard]] const ScanMatcherConfig& config() const { return config_; }

 private:
  ScanMatcherConfig config_;
  std::size_t max_points_;
  bool level_ = false;
  std::array<float, 9> rot_{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::vector<Point> levelled_;
  VirtualScanBuilder builder_;
  Icp2d icp_;
  bool have_reference_ = false;
  Pose2d velocity_;            ///< the last Ok motion (the next guess)
  bool have_velocity_ = false;
  MotionEstimate last_;
  std::uint64_t matched_ = 0, lost_ = 0, unconstrained_ = 0;
};

}  // namespace terraind::egomotion
