// Egomotion from scan registration (thesis 4.5): virtual scans of the real SemanticKITTI scans
// registered with 2D ICP, against the sequences' ground-truth poses.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/egomotion/icp2d.hpp"
#include "terraind/pipeline/egomotion/virtual_scan.hpp"
#include "test_data.hpp"
#include "tools/road_follow.hpp"

namespace ego = terraind::egomotion;

namespace {

struct PairError {
  double truth_m = 0.0, dt_m = 0.0, dyaw_deg = 0.0;
  ego::Icp2dStatus status{};
  double constraint_ratio = 0.0;  ///< Icp2dResult::constraint_ratio (a corridor: under 0.15)
};

/// Ground truth motion of scan i+1 in scan i's lidar frame, projected onto the plane.
ego::Pose2d truth(const std::vector<Eigen::Matrix4d>& poses, std::size_t i) {
  const Eigen::Matrix4d rel = poses[i].inverse() * poses[i + 1];
  return {rel(0, 3), rel(1, 3), std::atan2(rel(1, 0), rel(0, 0))};
}

std::vector<PairError> register_sequences(bool with_guess) {
  std::vector<PairError> out;
  ego::VirtualScanBuilder builder({}, 200000);
  ego::Icp2d icp({}, 4096);
  for (const char* seq : {"00", "01", "03", "04", "10"}) {
    const auto dir = terraind::test::data("semantickitti/sequences/" + std::string(seq));
    const auto poses = terraind::test::lidar_poses(dir);
    auto virtual_scan = [&](std::size_t i) -> const ego::VirtualScan& {
      return builder.build(terraind::test::kitti_scan(dir, static_cast<int>(i)));
    };
    // Each scan is built once: the reference (icp keeps its own copy of the points), then
    // the current scan, which becomes the next pair's reference.
    const ego::VirtualScan& first = virtual_scan(0);
    icp.set_reference(first.xs(), first.ys());
    ego::Pose2d last{};
    for (std::size_t i = 0; i + 1 < 10; ++i) {
      const ego::VirtualScan& vq = virtual_scan(i + 1);
      // The previous pair's motion as the guess (constant velocity: what the EKF would
      // predict without IMU), identity for a sequence's first pair.
      const ego::Icp2dResult r = icp.align(vq.xs(), vq.ys(), with_guess && i > 0 ? last : ego::Pose2d{});
      icp.set_reference(vq.xs(), vq.ys());
      last = r.pose;
      const ego::Pose2d t = truth(poses, i);
      PairError e;
      e.truth_m = std::hypot(t.x_m, t.y_m);
      e.dt_m = std::hypot(r.pose.x_m - t.x_m, r.pose.y_m - t.y_m);
      e.dyaw_deg = std::abs(std::remainder(r.pose.yaw_rad - t.yaw_rad, 2 * M_PI)) * 180.0 / M_PI;
      e.status = r.status;
      e.constraint_ratio = r.constraint_ratio;
      out.push_back(e);
    }
  }
  return out;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

struct Summary {
  double t_median = 0, t_max = 0, yaw_median = 0, yaw_max = 0, truth_median = 0;
  int trusted = 0;
};

Summary summarise(const std::vector<PairError>& errs) {
  std::vector<double> t, yaw, truth_m;
  Summary s;
  for (const auto& e : errs) {
    t.push_back(e.dt_m);
    yaw.push_back(e.dyaw_deg);
    truth_m.push_back(e.truth_m);
    s.trusted += e.status == ego::Icp2dStatus::Converged || e.status == ego::Icp2dStatus::MaxIterations;
  }
  s.t_median = quantile(t, 0.5);
  s.t_max = quantile(t, 1.0);
  s.yaw_median = quantile(yaw, 0.5);
  s.yaw_max = quantile(yaw, 1.0);
  s.truth_median = quantile(truth_m, 0.5);
  return s;
}

}  // namespace

TEST(Egomotion, IcpOnVirtualScansFollowsTheCarThroughFiveSequences) {
  // 45 consecutive pairs: city streets, a highway through fields, a country road, a straight
  // road with traffic, a suburban road in a turn; the car moves 0.13-1.35 m per scan.
  for (bool with_guess : {true, false}) {
    SCOPED_TRACE(with_guess ? "guess: the previous pair's motion" : "guess: none (identity)");
    const auto errs = register_sequences(with_guess);
    ASSERT_EQ(errs.size(), 45U);
    const Summary s = summarise(errs);
    std::printf("%s: translation error median %.3f max %.3f m (motion median %.2f m), yaw error median %.3f max %.3f deg\n",
                with_guess ? "with guess" : "from identity", s.t_median, s.t_max, s.truth_median, s.yaw_median, s.yaw_max);
    EXPECT_EQ(s.trusted, 45);  // none Unconstrained either: real streets fix the motion
    double least = 1.0;
    for (const auto& e : errs) least = std::min(least, e.constraint_ratio);
    std::printf("  least constraint ratio %.3f (a corridor's is about 0.1)\n", least);
    EXPECT_GT(least, 2.0 * ego::Icp2dConfig{}.min_constraint_ratio);
    // The poses themselves are good to about a centimetre and a few hundredths of a degree
    // per scan; without registration the error would be the motion itself.
    // (measured: median 2.6 cm, max 7.6 / 8.2 cm; yaw median 0.04 deg, max 0.16 deg)
    EXPECT_LT(s.t_median, 0.04);
    EXPECT_LT(s.t_max, 0.12);
    EXPECT_LT(s.yaw_median, 0.06);
    EXPECT_LT(s.yaw_max, 0.25);
  }
}

namespace {

/// A room seen from inside: four walls with a pillar, sampled every 5 cm (an L is not
/// enough: the pillar breaks the symmetry of a rectangle).
std::vector<Eigen::Vector2d> room() {
  std::vector<Eigen::Vector2d> pts;
  for (double s = -10; s <= 10; s += 0.05) {
    pts.emplace_back(s, 8.0);
    pts.emplace_back(s, -6.0);
  }
  for (double s = -6; s <= 8; s += 0.05) {
    pts.emplace_back(-10.0, s);
    pts.emplace_back(10.0, s);
  }
  for (double a = 0; a < 2 * M_PI; a += 0.05) pts.emplace_back(3.0 + 0.4 * std::cos(a), 2.0 + 0.4 * std::sin(a));
  return pts;
}

void split(const std::vector<Eigen::Vector2d>& pts, std::vector<float>& x, std::vector<float>& y) {
  x.clear();
  y.clear();
  for (const auto& p : pts) {
    x.push_back(static_cast<float>(p.x()));
    y.push_back(static_cast<float>(p.y()));
  }
}

}  // namespace

TEST(Egomotion, IcpRecoversAKnownMotionAndSaysWhenItCannot) {
  const ego::Pose2d motion{0.8, -0.3, 4.0 * M_PI / 180.0};
  const ego::Pose2d inv = ego::inverse(motion);
  // The current scan sees the same scene from the moved vehicle: q = motion^-1 p.
  auto seen_after_motion = [&](const std::vector<Eigen::Vector2d>& scene) {
    std::vector<Eigen::Vector2d> cur;
    for (const auto& p : scene) {
      const ego::Pose2d moved = ego::compose(inv, {p.x(), p.y(), 0.0});
      cur.emplace_back(moved.x_m, moved.y_m);
    }
    return cur;
  };
  // A forest: 200 trunks at least 1.5 m apart. Once the pairs are the true ones, one SVD
  // step (eq. 4.9-4.11) lands on the motion, to float precision.
  std::vector<Eigen::Vector2d> forest;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-25.0, 25.0);
  while (forest.size() < 200) {
    const Eigen::Vector2d p(u(rng), u(rng));
    bool apart = p.norm() > 3.0;
    for (const auto& q : forest) apart = apart && (p - q).norm() >= 1.5;
    if (apart) forest.push_back(p);
  }
  std::vector<float> rx, ry, cx, cy;
  split(forest, rx, ry);
  split(seen_after_motion(forest), cx, cy);
  ego::Icp2d icp({}, 4096);
  icp.set_reference(rx, ry);
  ego::Icp2dResult r = icp.align(cx, cy, {});
  EXPECT_EQ(r.status, ego::Icp2dStatus::Converged);
  EXPECT_NEAR(r.pose.x_m, motion.x_m, 1e-6);
  EXPECT_NEAR(r.pose.y_m, motion.y_m, 1e-6);
  EXPECT_NEAR(r.pose.yaw_rad, motion.yaw_rad, 1e-6);
  EXPECT_EQ(r.matches, 200U);
  EXPECT_LT(r.rms_m, 1e-5);

  // A room with walls sampled every 5 cm: point-to-point pairs can slide along the walls, and
  // the method may stall within about a sample spacing of the motion (a known property of
  // point-to-point ICP; real scans are not sampled on a regular lattice).
  const auto walls = room();
  split(walls, rx, ry);
  split(seen_after_motion(walls), cx, cy);
  icp.set_reference(rx, ry);
  r = icp.align(cx, cy, {});
  EXPECT_EQ(r.status, ego::Icp2dStatus::Converged);
  EXPECT_NEAR(r.pose.x_m, motion.x_m, 0.03);
  EXPECT_NEAR(r.pose.y_m, motion.y_m, 0.03);
  EXPECT_NEAR(r.pose.yaw_rad, motion.yaw_rad, 0.3 * M_PI / 180.0);

  // compose / inverse: motion * motion^-1 is the identity.
  const ego::Pose2d id = ego::compose(motion, inv);
  EXPECT_NEAR(id.x_m, 0.0, 1e-12);
  EXPECT_NEAR(id.y_m, 0.0, 1e-12);
  EXPECT_NEAR(id.yaw_rad, 0.0, 1e-12);

  // One straight wall: sliding along it changes nothing, so it is not trusted.
  std::vector<float> wx, wy;
  for (double s = -10; s <= 10; s += 0.05) {
    wx.push_back(static_cast<float>(s));
    wy.push_back(5.0F);
  }
  icp.set_reference(wx, wy);
  r = icp.align(wx, wy, {0.2, 0.0, 0.0});
  EXPECT_EQ(r.status, ego::Icp2dStatus::Degenerate);

  // Nothing within reach of the reference: the guess is kept and flagged.
  std::vector<float> fx(rx), fy(ry);
  for (auto& v : fx) v += 40.0F;
  icp.set_reference(rx, ry);
  const ego::Pose2d guess{0.1, 0.2, 0.01};
  r = icp.align(fx, fy, guess);
  EXPECT_EQ(r.status, ego::Icp2dStatus::TooFewMatches);
  EXPECT_EQ(r.pose.x_m, guess.x_m);
  EXPECT_EQ(r.matches, 0U);

  // A wild guess (a position jump of 1e12 m, NaN) moves every point off the search grid, too
  // far out for an int cell index: no pairs, the guess comes back as it was.
  for (const ego::Pose2d wild : {ego::Pose2d{1e12, 0.0, 0.0}, ego::Pose2d{0.0, -1e300, 0.0},
                                 ego::Pose2d{std::nan(""), 0.0, 0.0}}) {
    r = icp.align(rx, ry, wild);
    EXPECT_EQ(r.status, ego::Icp2dStatus::TooFewMatches);
    EXPECT_EQ(r.matches, 0U);
  }
  // reference points off the grid or not finite are left out of it: only the finite ones pair
  std::vector<float> ox(rx), oy(ry);
  ox.push_back(3e38F);
  oy.push_back(0.0F);
  ox.push_back(std::numeric_limits<float>::quiet_NaN());
  oy.push_back(1.0F);
  icp.set_reference(ox, oy);
  r = icp.align(rx, ry, {});
  EXPECT_EQ(r.status, ego::Icp2dStatus::Converged);
  EXPECT_EQ(r.matches, rx.size());
}

namespace {

void add(std::vector<terraind::Point>& pts, double x, double y, double z) {
  terraind::Point p;
  p.x_m = static_cast<float>(x);
  p.y_m = static_cast<float>(y);
  p.z_m = static_cast<float>(z);
  pts.push_back(p);
}

}  // namespace

TEST(Egomotion, VirtualScanTakesTheNearestMidHeightReadingAboveTheGround) {
  // Sensor 1.73 m above flat ground. Along +x (ray 0): a kerb at 5 m (0.15 m high), a branch
  // overhead at 7 m (2.6 m above the ground), a wall from 12 m. Along +y: a road climbing at
  // 10 % from 4 m on, and a post at 20 m on it (x slightly negative: bearings just past 90
  // deg fall in ray rays / 4). Along -x: ground only.
  const double g = -1.73;
  std::vector<terraind::Point> pts;
  for (double r = 3; r < 30; r += 0.1) {
    add(pts, r, 0.02, r < 12 ? g : g + 0.5 * (r - 12) / 18);  // the ground, then the wall's face
    add(pts, -r, 0.0, g);
    add(pts, -0.02, r, r < 4 ? g : g + 0.1 * (r - 4));
  }
  add(pts, 5.0, 0.02, g + 0.15);
  add(pts, 7.0, 0.02, g + 2.6);
  for (double z = g; z < g + 3.0; z += 0.1) {
    add(pts, 12.05, 0.03, z);
    add(pts, 12.15, 0.03, z);
    add(pts, 12.45, 0.03, z);
  }
  const double post_z = g + 0.1 * 16;
  for (double z = post_z; z < post_z + 1.5; z += 0.1) add(pts, -0.03, 20.1, z);
  ego::VirtualScanBuilder b({}, 10000);
  const ego::VirtualScan& vs = b.build(pts);
  const int rays = b.config().rays;
  // +x: the wall (median of the cell's in-band readings: 12.05, 12.15, 12.45 -> 12.15 m).
  EXPECT_NEAR(vs.range_m[0], 12.15, 1e-3);
  EXPECT_NEAR(vs.ground_z_m[0], g, 1e-3);
  // +y: the post, on a ground model that followed the climb.
  EXPECT_NEAR(vs.range_m[static_cast<std::size_t>(rays / 4)], 20.1, 0.05);
  EXPECT_NEAR(vs.ground_z_m[static_cast<std::size_t>(rays / 4)], post_z, 0.1);
  // -x: ground only, no entry.
  EXPECT_EQ(vs.range_m[static_cast<std::size_t>(rays / 2)], 0.0F);
  EXPECT_EQ(vs.valid, 2U);
  EXPECT_EQ(vs.xs().size(), 2U);
  EXPECT_NEAR(b.bearing_rad(rays / 4), M_PI / 2 + M_PI / rays, 1e-9);
  // A corrupt return on the ground before the wall, 1e38 m down (or 2 km up), is left out: the
  // ground model would follow it down (any descent continues the ground) and lose the wall.
  add(pts, 8.0, 0.02, -1e38);
  add(pts, 9.0, 0.02, 2000.0);
  const ego::VirtualScan& again = b.build(pts);
  EXPECT_NEAR(again.range_m[0], 12.15, 1e-3);
  EXPECT_NEAR(again.ground_z_m[0], g, 1e-3);
  EXPECT_EQ(again.valid, 2U);
  EXPECT_THROW(ego::VirtualScanBuilder({.rays = 720, .range_bin_m = 0.0}, 10), std::invalid_argument);
  // With no minimum range (allowed), points on the sensor's axis, as the self-filter leaves
  // the vehicle's returns, have no bearing: left out, the rest as before.
  for (int k = 0; k < 50; ++k) add(pts, 0.0, 0.0, g + 0.02 * k);
  ego::VirtualScanBuilder near({.min_range_m = 0.0}, 10000);
  const ego::VirtualScan& axis = near.build(pts);
  EXPECT_NEAR(axis.range_m[0], 12.15, 1e-3);
  EXPECT_NEAR(axis.range_m[static_cast<std::size_t>(rays / 4)], 20.1, 0.05);
  EXPECT_EQ(axis.valid, 2U);
}
