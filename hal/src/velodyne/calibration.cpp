// Calibration loading: Velodyne db.xml (boost serialization archive, as VeloView and the
// sensors' CDs ship it) and the ROS velodyne driver's yaml. Units on disk: db.xml in cm and
// degrees, ROS yaml in metres and radians; everything in memory is metres and radians.
#include "terraind/hal/velodyne/calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

#include "xml_reader.hpp"

namespace terraind::hal::velodyne {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kCmToM = 0.01;

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw CalibrationError("calibration " + origin + ": " + what);
}

std::optional<double> to_double(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\n' ||
                        s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\n' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

/// Checks what the sensor needs and drops padding (see real_laser_count()).
Calibration finish(Calibration cal, std::size_t real_count, SensorModel expected,
                   const std::string& origin) {
  if (cal.lasers.empty()) fail(origin, "no lasers");
  // (a db.xml whose enabled_ starts with 0 leaves none: its lasers are padding from the first)
  if (real_count == 0) fail(origin, "no enabled lasers (enabled_ of laser 0 is 0)");
  cal.lasers.resize(real_count);
  if (expected != SensorModel::Unknown) {
    const std::size_t need = laser_count(expected);
    if (real_count < need) {
      fail(origin, "has " + std::to_string(real_count) + " lasers, " +
                       std::string(to_string(expected)) + " needs " + std::to_string(need));
    }
    if (real_count > need) {
      fail(origin, "has " + std::to_string(real_count) + " lasers but " +
                       std::string(to_string(expected)) + " has " + std::to_string(need) +
                       " (calibration of another sensor?)");
    }
  }
  for (std::size_t i = 0; i < cal.lasers.size(); ++i) {
    const auto& l = cal.lasers[i];
    if (l.min_intensity < 0 || l.max_intensity > 255 || l.min_intensity > l.max_intensity) {
      fail(origin, "laser " + std::to_string(i) + ": min_intensity/max_intensity " +
                       std::to_string(l.min_intensity) + "/" + std::to_string(l.max_intensity) +
                       " outside 0..255 or crossed");
    }
    if (std::abs(l.vert_correction_rad) > std::numbers::pi / 2.0) {
      fail(origin, "laser " + std::to_string(i) + ": vert_correction outside +-90 degrees");
    }
    // Real sensors need a few degrees; a turn's worth is a unit mix-up (radians, hundredths).
    if (std::abs(l.rot_correction_rad) > std::numbers::pi) {
      fail(origin, "laser " + std::to_string(i) + ": rot_correction " +
                       std::to_string(l.rot_correction_rad * 180.0 / std::numbers::pi) +
                       " degrees, outside +-180");
    }
  }
  cal.source = origin;
  return cal;
}

bool all_zero(const LaserCalibration& l) {
  return l.rot_correction_rad == 0.0 && l.vert_correction_rad == 0.0 &&
         l.dist_correction_m == 0.0 && l.dist_correction_x_m == 0.0 &&
         l.dist_correction_y_m == 0.0 && l.vert_offset_m == 0.0 && l.horiz_offset_m == 0.0 &&
         l.focal_distance_m == 0.0 && l.focal_slope == 0.0;
}

std::size_t trailing_trim(const std::vector<LaserCalibration>& lasers) {
  std::size_t n = lasers.size();
  while (n > 0 && all_zero(lasers[n - 1])) --n;
  return n;
}

// ---------------------------------------------------------------- db.xml
double xml_number(const xml::Node& n, const std::string& origin, const std::string& where) {
  const auto v = to_double(n.text);
  if (!v) fail(origin, where + ": '" + n.text + "' is not a number (line " +
                           std::to_string(n.line) + ")");
  return *v;
}

/// `<name><count>N</count>[<item_version/>]<item>v</item>...</name>`: the items' numbers.
std::vector<double> xml_items(const xml::Node& parent, const std::string& origin,
                              const std::string& name) {
  std::vector<double> out;
  for (const auto& c : parent.children) {
    if (c.name == "item") out.push_back(xml_number(c, origin, name + " item"));
  }
  if (const auto* count = parent.child("count")) {
    const double n = xml_number(*count, origin, name + " count");
    if (n != static_cast<double>(out.size())) {
      fail(origin, name + ": count says " + count->text + " but " + std::to_string(out.size()) +
                       " items follow (line " + std::to_string(parent.line) + ")");
    }
  }
  return out;
}

}  // namespace

Calibration parse_db_xml(std::string_view text, const std::string& origin,
                         SensorModel expected) {
  xml::Node root;
  try {
    root = xml::parse(text);
  } catch (const xml::ParseError& e) {
    fail(origin, std::string("not well-formed XML: ") + e.what());
  }
  const xml::Node* db = nullptr;
  if (root.name == "boost_serialization") db = root.child("DB");
  if (db == nullptr) fail(origin, "no <boost_serialization><DB> element (not a Velodyne db.xml)");

  Calibration cal;
  if (const auto* lsb = db->child("distLSB_")) {
    cal.distance_lsb_m = xml_number(*lsb, origin, "distLSB_") * kCmToM;
    if (!(cal.distance_lsb_m > 0.0)) fail(origin, "distLSB_ must be positive");
  }
  const xml::Node* points = db->child("points_");
  if (points == nullptr) fail(origin, "no <points_> element");

  std::vector<std::optional<LaserCalibration>> by_id;
  std::size_t index = 0;
  for (const auto& item : points->children) {
    if (item.name != "item") continue;
    const std::string where_item = "laser entry " + std::to_string(index);
    const xml::Node* px = item.child("px");
    if (px == nullptr) fail(origin, where_item + ": no <px> (line " + std::to_string(item.line) + ")");
    const xml::Node* id_node = px->child("id_");
    if (id_node == nullptr) fail(origin, where_item + ": missing id_");
    const double idv = xml_number(*id_node, origin, where_item + " id_");
    if (idv < 0 || idv > 127 || idv != std::floor(idv)) {
      fail(origin, where_item + ": id_ " + id_node->text + " is not a laser number 0..127");
    }
    const auto id = static_cast<std::size_t>(idv);
    const std::string where = "laser " + std::to_string(id);
    auto field = [&](const char* name, bool mandatory) -> std::optional<double> {
      const xml::Node* n = px->child(name);
      if (n == nullptr) {
        if (mandatory) fail(origin, where + ": missing mandatory field " + name);
        return std::nullopt;
      }
      return xml_number(*n, origin, where + " " + name);
    };
    LaserCalibration l;
    l.rot_correction_rad = *field("rotCorrection_", true) * kDegToRad;
    l.vert_correction_rad = *field("vertCorrection_", true) * kDegToRad;
    l.dist_correction_m = field("distCorrection_", false).value_or(0.0) * kCmToM;
    const auto dx = field("distCorrectionX_", false);
    const auto dy = field("distCorrectionY_", false);
    l.dist_correction_x_m = dx.value_or(0.0) * kCmToM;
    l.dist_correction_y_m = dy.value_or(0.0) * kCmToM;
    // db.xml has no flag: the two-point correction exists where its values were measured.
    l.two_pt_correction = (dx && *dx != 0.0) || (dy && *dy != 0.0);
    l.vert_offset_m = field("vertOffsetCorrection_", false).value_or(0.0) * kCmToM;
    l.horiz_offset_m = field("horizOffsetCorrection_", false).value_or(0.0) * kCmToM;
    l.focal_distance_m = field("focalDistance_", false).value_or(0.0) * kCmToM;
    l.focal_slope = field("focalSlope_", false).value_or(0.0);
    if (by_id.size() <= id) by_id.resize(id + 1);
    if (by_id[id]) fail(origin, where + ": id_ appears twice");
    by_id[id] = l;
    ++index;
  }
  for (std::size_t i = 0; i < by_id.size(); ++i) {
    if (!by_id[i]) fail(origin, "laser " + std::to_string(i) + " missing (ids must be 0..N-1)");
    cal.lasers.push_back(*by_id[i]);
  }
  const std::size_t n = cal.lasers.size();

  auto per_laser = [&](const char* name, auto apply) {
    const xml::Node* node = db->child(name);
    if (node == nullptr) return false;
    const auto values = xml_items(*node, origin, name);
    for (std::size_t i = 0; i < std::min(n, values.size()); ++i) apply(i, values[i]);
    return true;
  };
  auto intensity = [&](double v, std::size_t i, const char* name) {
    if (v < 0 || v > 255 || v != std::floor(v)) {
      fail(origin, "laser " + std::to_string(i) + ": " + name + " " + std::to_string(v) +
                       " is not an integer 0..255");
    }
    return static_cast<int>(v);
  };
  per_laser("minIntensity_", [&](std::size_t i, double v) {
    cal.lasers[i].min_intensity = intensity(v, i, "minIntensity_");
  });
  per_laser("maxIntensity_", [&](std::size_t i, double v) {
    cal.lasers[i].max_intensity = intensity(v, i, "maxIntensity_");
  });
  // Padding: the HDL-32 / VLP-16 files carry 64 entries; enabled_ marks the sensor's own
  // lasers (the VLP-16 file even repeats lasers 0-15 as 16-31, so zeros alone do not tell).
  std::size_t real = trailing_trim(cal.lasers);
  std::size_t enabled_lead = 0;
  const bool has_enabled = per_laser("enabled_", [&](std::size_t i, double v) {
    if (v != 0.0 && enabled_lead == i) enabled_lead = i + 1;
  });
  if (has_enabled) real = enabled_lead;
  if (expected != SensorModel::Unknown && real > laser_count(expected) &&
      trailing_trim(cal.lasers) >= laser_count(expected) && !has_enabled) {
    real = laser_count(expected);
  }
  return finish(std::move(cal), real, expected, origin);
}

// ---------------------------------------------------------------- ROS yaml
Calibration parse_ros_yaml(std::string_view text, const std::string& origin,
                           SensorModel expected) {
  YAML::Node doc;
  try {
    doc = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    fail(origin, std::string("not valid YAML: ") + e.what());
  }
  if (!doc.IsMap()) fail(origin, "top level is not a mapping (not a ROS velodyne calibration)");
  auto line_of = [](const YAML::Node& n) { return " (line " + std::to_string(n.Mark().line + 1) + ")"; };
  auto number = [&](const YAML::Node& n, const std::string& where) {
    if (!n.IsScalar()) fail(origin, where + ": not a number" + line_of(n));
    const auto v = to_double(n.Scalar());
    if (!v) fail(origin, where + ": '" + n.Scalar() + "' is not a number" + line_of(n));
    return *v;
  };
  Calibration cal;
  std::optional<std::size_t> num_lasers;
  YAML::Node lasers;
  for (const auto& kv : doc) {
    const auto key = kv.first.as<std::string>();
    if (key == "lasers") {
      lasers = kv.second;
    } else if (key == "num_lasers") {
      const double v = number(kv.second, "num_lasers");
      if (v < 1 || v > 128 || v != std::floor(v)) fail(origin, "num_lasers out of range");
      num_lasers = static_cast<std::size_t>(v);
    } else if (key == "distance_resolution") {
      cal.distance_lsb_m = number(kv.second, "distance_resolution");
      if (!(cal.distance_lsb_m > 0.0)) fail(origin, "distance_resolution must be positive");
    } else {
      fail(origin, "unknown key '" + key + "'" + line_of(kv.first));
    }
  }
  if (!lasers || !lasers.IsSequence()) fail(origin, "no 'lasers' sequence");
  std::vector<std::optional<LaserCalibration>> by_id;
  std::size_t index = 0;
  for (const auto& entry : lasers) {
    const std::string where_entry = "laser entry " + std::to_string(index) + line_of(entry);
    if (!entry.IsMap()) fail(origin, where_entry + ": not a mapping");
    const YAML::Node id_node = entry["laser_id"];
    if (!id_node) fail(origin, where_entry + ": missing laser_id");
    const double idv = number(id_node, where_entry + " laser_id");
    if (idv < 0 || idv > 127 || idv != std::floor(idv)) fail(origin, where_entry + ": bad laser_id");
    const auto id = static_cast<std::size_t>(idv);
    const std::string where = "laser " + std::to_string(id);
    LaserCalibration l;
    bool have_rot = false, have_vert = false;
    for (const auto& kv : entry) {
      const auto key = kv.first.as<std::string>();
      const std::string w = where + " " + key;
      if (key == "laser_id") continue;
      if (key == "two_pt_correction_available") {
        try {
          l.two_pt_correction = kv.second.as<bool>();
        } catch (const YAML::Exception&) {
          fail(origin, w + ": not a boolean" + line_of(kv.second));
        }
        continue;
      }
      const double v = number(kv.second, w);
      if (key == "rot_correction") { l.rot_correction_rad = v; have_rot = true; }
      else if (key == "vert_correction") { l.vert_correction_rad = v; have_vert = true; }
      else if (key == "dist_correction") l.dist_correction_m = v;
      else if (key == "dist_correction_x") l.dist_correction_x_m = v;
      else if (key == "dist_correction_y") l.dist_correction_y_m = v;
      else if (key == "vert_offset_correction") l.vert_offset_m = v;
      else if (key == "horiz_offset_correction") l.horiz_offset_m = v;
      else if (key == "focal_distance") l.focal_distance_m = v;
      else if (key == "focal_slope") l.focal_slope = v;
      else if (key == "min_intensity" || key == "max_intensity") {
        if (v < 0 || v > 255 || v != std::floor(v)) fail(origin, w + ": not an integer 0..255" + line_of(kv.second));
        (key == "min_intensity" ? l.min_intensity : l.max_intensity) = static_cast<int>(v);
      } else {
        fail(origin, where + ": unknown key '" + key + "'" + line_of(kv.first));
      }
    }
    if (!have_rot) fail(origin, where + ": missing mandatory field rot_correction");
    if (!have_vert) fail(origin, where + ": missing mandatory field vert_correction");
    if (by_id.size() <= id) by_id.resize(id + 1);
    if (by_id[id]) fail(origin, where + ": laser_id appears twice");
    by_id[id] = l;
    ++index;
  }
  for (std::size_t i = 0; i < by_id.size(); ++i) {
    if (!by_id[i]) fail(origin, "laser " + std::to_string(i) + " missing (ids must be 0..N-1)");
    cal.lasers.push_back(*by_id[i]);
  }
  if (num_lasers && *num_lasers != cal.lasers.size()) {
    fail(origin, "num_lasers says " + std::to_string(*num_lasers) + " but " +
                     std::to_string(cal.lasers.size()) + " lasers are listed");
  }
  const std::size_t real = cal.lasers.size();
  return finish(std::move(cal), real, expected, origin);
}

Calibration load_calibration(const std::filesystem::path& file, SensorModel expected) {
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file.string(), "cannot be opened");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const auto first = text.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
  if (first != std::string::npos && text[first] == '<') {
    return parse_db_xml(text, file.string(), expected);
  }
  return parse_ros_yaml(text, file.string(), expected);
}

std::size_t real_laser_count(const Calibration& cal) { return cal.lasers.size(); }

Calibration default_calibration(SensorModel model) {
  Calibration cal;
  cal.source = "factory vertical angles of the " + std::string(to_string(model));
  if (model == SensorModel::Hdl32e) {
    // HDL-32E manual, "Laser firing sequence": lasers alternate between the lower and the
    // upper half of the 41.3 degree field, 1.33 degrees apart.
    static constexpr std::array<double, 32> kVertDeg = {
        -30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33, -25.33, -4.00, -24.00,
        -2.67,  -22.67, -1.33, -21.33, 0.00,  -20.00, 1.33,  -18.67, 2.67,  -17.33, 4.00,
        -16.00, 5.33,  -14.67, 6.67,  -13.33, 8.00,  -12.00, 9.33,  -10.67, 10.67};
    for (double d : kVertDeg) {
      LaserCalibration l;
      l.vert_correction_rad = d * kDegToRad;
      cal.lasers.push_back(l);
    }
    return cal;
  }
  if (model == SensorModel::Vlp16) {
    // VLP-16 manual: -15..15 degrees in 2 degree steps, interleaved low/high.
    for (int i = 0; i < 16; ++i) {
      LaserCalibration l;
      const int deg = (i % 2 == 0) ? -15 + i : i;
      l.vert_correction_rad = deg * kDegToRad;
      cal.lasers.push_back(l);
    }
    return cal;
  }
  throw CalibrationError("the " + std::string(to_string(model)) +
                         " has no factory default calibration: give its db.xml or yaml file");
}

}  // namespace terraind::hal::velodyne
