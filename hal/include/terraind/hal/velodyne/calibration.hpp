// Per-laser calibration of a Velodyne sensor, loaded from Velodyne's db.xml (boost
// serialization layout) or from the ROS velodyne driver's yaml layout. All lengths in metres,
// all angles in radians, whatever unit the file uses (db.xml: cm and degrees).
#pragma once

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "terraind/hal/velodyne/sensor.hpp"

namespace terraind::hal::velodyne {

/// Rejection of a calibration file; the message names the file, laser and field.
struct CalibrationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One laser. Defaults are the neutral values a missing optional field takes.
struct LaserCalibration {
  double rot_correction_rad = 0.0;    ///< subtracted from the block azimuth (mandatory)
  double vert_correction_rad = 0.0;   ///< elevation of the beam (mandatory)
  double dist_correction_m = 0.0;     ///< added to every range
  bool two_pt_correction = false;     ///< 64E: interpolate x/y distance corrections
  double dist_correction_x_m = 0.0;
  double dist_correction_y_m = 0.0;
  double vert_offset_m = 0.0;         ///< beam origin above the sensor's centre plane
  double horiz_offset_m = 0.0;        ///< beam origin beside the rotation axis
  double focal_distance_m = 0.0;      ///< intensity correction (64E); 0 with slope 0: none
  double focal_slope = 0.0;
  int min_intensity = 0;
  int max_intensity = 255;
};

struct Calibration {
  std::vector<LaserCalibration> lasers;  ///< index = laser id (64E: 0-31 upper, 32-63 lower)
  double distance_lsb_m = kDistanceLsbM;
  std::string source;                    ///< file it came from, for messages

  [[nodiscard]] std::size_t size() const { return lasers.size(); }
};

/// Loads db.xml or ROS yaml (chosen by content: an XML declaration or a `<` start means
/// db.xml). `expected` (when known) keeps only that sensor's lasers of a padded db.xml and
/// rejects files with fewer lasers. Throws CalibrationError.
Calibration load_calibration(const std::filesystem::path& file,
                             SensorModel expected = SensorModel::Unknown);

/// Parsers on file text; `origin` names the file in messages.
Calibration parse_db_xml(std::string_view text, const std::string& origin,
                         SensorModel expected = SensorModel::Unknown);
Calibration parse_ros_yaml(std::string_view text, const std::string& origin,
                           SensorModel expected = SensorModel::Unknown);

/// Lasers that carry a real calibration: db.xml files of the HDL-32E and VLP-16 pad to 64
/// entries with all-zero lasers; this counts the leading lasers before the all-zero tail.
std::size_t real_laser_count(const Calibration& cal);

/// Factory vertical angles (HDL-32E manual; VLP-16 manual), no other corrections.
Calibration default_calibration(SensorModel model);

}  // namespace terraind::hal::velodyne
