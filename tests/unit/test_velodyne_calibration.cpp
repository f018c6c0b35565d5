// Calibration loading from the real db.xml and ROS yaml files, neutral defaults, padding,
// and rejection of malformed files naming laser and field.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "terraind/hal/velodyne/calibration.hpp"
#include "test_data.hpp"
#include "velodyne_test_util.hpp"

namespace vd = terraind::hal::velodyne;
using terraind::test::data;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
vd::Calibration load(const std::string& name, vd::SensorModel m = vd::SensorModel::Unknown) {
  return vd::load_calibration(data("velodyne/calibration/" + name), m);
}
std::string error_of(const std::string& text, bool xml, vd::SensorModel m = vd::SensorModel::Unknown) {
  try {
    if (xml) (void)vd::parse_db_xml(text, "test.xml", m);
    else (void)vd::parse_ros_yaml(text, "test.yaml", m);
  } catch (const vd::CalibrationError& e) {
    return e.what();
  }
  return "";
}
std::string slurp(const std::string& name) {
  std::ifstream f(data("velodyne/calibration/" + name));
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
}  // namespace

TEST(VelodyneCalibration, LaserCountsOfEveryRealFile) {
  EXPECT_EQ(load("hdl64e-atwall.db.xml").size(), 64U);
  EXPECT_EQ(load("HDL-64.db.xml").size(), 64U);
  EXPECT_EQ(load("HDL-32.db.xml").size(), 32U);  // 64 entries, enabled_ marks 32
  EXPECT_EQ(load("VLP-16.db.xml").size(), 16U);  // 64 entries, 16-31 repeat 0-15, then zeros
  EXPECT_EQ(load("64e_utexas.yaml").size(), 64U);
  EXPECT_EQ(load("64e_s2.1-sztaki.yaml").size(), 64U);
  EXPECT_EQ(load("32db.yaml").size(), 32U);
  EXPECT_EQ(load("VLP16db.yaml").size(), 16U);
  EXPECT_EQ(load("HDL-32.db.xml", vd::SensorModel::Hdl32e).size(), 32U);
}

TEST(VelodyneCalibration, DbXmlUnitsCentimetresAndDegrees) {
  // hdl64e-atwall.db.xml laser 0: rot -5.3328056 deg, vert -7.2988362 deg, dist 111 cm,
  // x 118 cm, y 118 cm, vert offset 19.736338 cm, horiz offset 2.5999999 cm.
  const auto c = load("hdl64e-atwall.db.xml");
  const auto& l = c.lasers[0];
  EXPECT_NEAR(l.rot_correction_rad, -5.3328056 * kDeg, 1e-12);
  EXPECT_NEAR(l.vert_correction_rad, -7.2988362 * kDeg, 1e-12);
  EXPECT_NEAR(l.dist_correction_m, 1.11, 1e-12);
  EXPECT_NEAR(l.dist_correction_x_m, 1.18, 1e-12);
  EXPECT_NEAR(l.dist_correction_y_m, 1.18, 1e-12);
  EXPECT_NEAR(l.vert_offset_m, 0.19736338, 1e-12);
  EXPECT_NEAR(l.horiz_offset_m, 0.025999999, 1e-12);
  EXPECT_TRUE(l.two_pt_correction);
  EXPECT_NEAR(c.distance_lsb_m, 0.002, 1e-15);  // distLSB_ 0.2 cm
  // HDL-64.db.xml: ids written as "0.0", focal distance 1700 cm, slope 1.2, intensity 0..255.
  const auto h = load("HDL-64.db.xml");
  EXPECT_NEAR(h.lasers[0].focal_distance_m, 17.0, 1e-12);
  EXPECT_NEAR(h.lasers[0].focal_slope, 1.2, 1e-12);
  EXPECT_NEAR(h.lasers[0].dist_correction_m, 1.238, 1e-12);
  EXPECT_EQ(h.lasers[0].max_intensity, 255);
  // HDL-32 entries carry zero two-point values: no two-point correction.
  EXPECT_FALSE(load("HDL-32.db.xml").lasers[0].two_pt_correction);
}

TEST(VelodyneCalibration, YamlAndDbXmlOfTheSameSensorAgree) {
  const std::pair<const char*, const char*> pairs[] = {{"32db.yaml", "HDL-32.db.xml"},
                                                       {"VLP16db.yaml", "VLP-16.db.xml"}};
  for (const auto& [y, x] : pairs) {
    const auto a = load(y);
    const auto b = load(x);
    ASSERT_EQ(a.size(), b.size()) << y;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_NEAR(a.lasers[i].vert_correction_rad, b.lasers[i].vert_correction_rad, 0.01 * kDeg)
          << y << " laser " << i;
      EXPECT_NEAR(a.lasers[i].rot_correction_rad, b.lasers[i].rot_correction_rad, 0.01 * kDeg);
    }
  }
}

TEST(VelodyneCalibration, MissingOptionalFieldsTakeNeutralValues) {
  const auto u = load("64e_utexas.yaml");  // no horiz_offset_correction at all
  for (const auto& l : u.lasers) EXPECT_EQ(l.horiz_offset_m, 0.0);
  EXPECT_TRUE(u.lasers[0].two_pt_correction);
  EXPECT_NEAR(u.lasers[0].dist_correction_m, 0.100000001490116, 1e-15);
  const auto r32 = load("32db.yaml");  // no min/max intensity, no two_pt flag
  for (const auto& l : r32.lasers) {
    EXPECT_EQ(l.min_intensity, 0);
    EXPECT_EQ(l.max_intensity, 255);
    EXPECT_FALSE(l.two_pt_correction);
  }
  const auto s = load("64e_s2.1-sztaki.yaml");  // min_intensity on 44 lasers only
  EXPECT_EQ(s.lasers[0].min_intensity, 30);
  EXPECT_EQ(s.lasers[0].max_intensity, 235);
  EXPECT_EQ(s.lasers[1].min_intensity, 40);
  std::size_t with_min = 0;
  for (const auto& l : s.lasers) with_min += l.min_intensity != 0 ? 1U : 0U;
  EXPECT_LE(with_min, 44U);
  EXPECT_GT(with_min, 20U);
  EXPECT_NEAR(s.lasers[0].focal_distance_m, 12.0, 1e-12);
  EXPECT_NEAR(s.lasers[0].horiz_offset_m, 0.025999999, 1e-12);
}

TEST(VelodyneCalibration, DefaultHdl32eAngles) {
  const auto c = vd::default_calibration(vd::SensorModel::Hdl32e);
  ASSERT_EQ(c.size(), 32U);
  const auto y = load("32db.yaml");
  for (std::size_t i = 0; i < 32; ++i) {
    EXPECT_NEAR(c.lasers[i].vert_correction_rad, y.lasers[i].vert_correction_rad, 0.01 * kDeg) << i;
  }
  EXPECT_NEAR(c.lasers[0].vert_correction_rad, -30.67 * kDeg, 1e-12);
  EXPECT_NEAR(c.lasers[31].vert_correction_rad, 10.67 * kDeg, 1e-12);
  EXPECT_THROW((void)vd::default_calibration(vd::SensorModel::Hdl64e), vd::CalibrationError);
}

TEST(VelodyneCalibration, RejectsMalformedFilesNamingLaserAndField) {
  std::string xml = slurp("HDL-32.db.xml");
  {
    std::string bad = xml;
    const auto at = bad.find("<vertCorrection_>-29.33</vertCorrection_>");  // laser 2
    ASSERT_NE(at, std::string::npos);
    bad.replace(at, 41, "<vertCorrection_>-29.3x3</vertCorrection_>");
    const auto e = error_of(bad, true);
    EXPECT_NE(e.find("laser 2"), std::string::npos) << e;
    EXPECT_NE(e.find("vertCorrection_"), std::string::npos) << e;
    EXPECT_NE(e.find("-29.3x3"), std::string::npos) << e;
  }
  {
    std::string bad = xml;
    const auto at = bad.find("<rotCorrection_>0</rotCorrection_>",
                             bad.find("<id_>5</id_>"));
    bad.erase(at, std::string("<rotCorrection_>0</rotCorrection_>").size());
    const auto e = error_of(bad, true);
    EXPECT_NE(e.find("laser 5"), std::string::npos) << e;
    EXPECT_NE(e.find("missing mandatory field rotCorrection_"), std::string::npos) << e;
  }
  {  // laser 0 disabled: the enabled lasers that lead the table are none (found by fuzzing)
    std::string bad = xml;
    const auto at = bad.find("<item>1</item>", bad.find("<enabled_"));
    ASSERT_NE(at, std::string::npos);
    bad.replace(at, 14, "<item>0</item>");
    const auto e = error_of(bad, true, vd::SensorModel::Unknown);
    EXPECT_NE(e.find("no enabled lasers"), std::string::npos) << e;
  }
  {  // a rotational correction beyond half a turn (the decoder folds the azimuth once)
    std::string bad = xml;
    const auto at = bad.find("<rotCorrection_>0</rotCorrection_>", bad.find("<id_>5</id_>"));
    bad.replace(at, 34, "<rotCorrection_>800</rotCorrection_>");
    const auto e = error_of(bad, true);
    EXPECT_NE(e.find("laser 5: rot_correction 800"), std::string::npos) << e;
    EXPECT_NE(e.find("outside +-180"), std::string::npos) << e;
  }
  {
    std::string bad = xml;
    bad.replace(bad.find("</points_>"), 10, "</pointz_>");
    EXPECT_NE(error_of(bad, true).find("not well-formed"), std::string::npos);
  }
  // Fewer lasers than the sensor has.
  EXPECT_NE(error_of(slurp("VLP-16.db.xml"), true, vd::SensorModel::Hdl32e).find("needs 32"),
            std::string::npos);
  EXPECT_NE(error_of(slurp("VLP16db.yaml"), false, vd::SensorModel::Hdl64e).find("needs 64"),
            std::string::npos);
  // More lasers than the sensor has: a calibration of another sensor.
  EXPECT_NE(error_of(slurp("32db.yaml"), false, vd::SensorModel::Vlp16).find("another sensor"),
            std::string::npos);

  const std::string yaml = slurp("VLP16db.yaml");
  {
    std::string bad = yaml;
    const auto at = bad.find("vert_correction", bad.find("laser_id: 3,"));
    bad.replace(at, 15, "vert_korrection");
    const auto e = error_of(bad, false);
    EXPECT_NE(e.find("laser 3"), std::string::npos) << e;
    EXPECT_NE(e.find("vert_korrection"), std::string::npos) << e;
  }
  {
    std::string bad = yaml;
    const auto at = bad.find("rot_correction: 0.0", bad.find("laser_id: 7,"));
    bad.replace(at, 19, "rot_correction: abc");
    const auto e = error_of(bad, false);
    EXPECT_NE(e.find("laser 7 rot_correction"), std::string::npos) << e;
    EXPECT_NE(e.find("line"), std::string::npos) << e;
  }
  {  // ROS yaml holds radians: 4 rad is 229 degrees
    std::string bad = yaml;
    const auto at = bad.find("rot_correction: 0.0", bad.find("laser_id: 7,"));
    bad.replace(at, 19, "rot_correction: 4.0");
    const auto e = error_of(bad, false);
    EXPECT_NE(e.find("laser 7: rot_correction 229"), std::string::npos) << e;
  }
  EXPECT_NE(error_of("lasers: [{laser_id: 0, rot_correction: 0}]", false).find(
                "missing mandatory field vert_correction"),
            std::string::npos);
  EXPECT_NE(error_of("lasers: []\nnum_lasers: 2\n", false).find("num_lasers"), std::string::npos);
  EXPECT_FALSE(error_of("foo: [", false).empty());
}
