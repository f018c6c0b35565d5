// The planner on the real SemanticKITTI scans of ../shared/data/semantickitti: the commanded
// steering must follow the road the car drove (ground-truth poses). The grid comes from the
// scans' labelled points (see road_follow.hpp), so this checks the planner on real street
// geometry independently of the classifier; the goal is the car's own position 25 m further
// along its route, the way a GPS waypoint on the route would be given.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "terraind/config/label_map.hpp"
#include "terraind/pipeline/planner/planner.hpp"
#include "test_data.hpp"
#include "tools/road_follow.hpp"

using namespace terraind;

namespace {

struct Row {
  std::string seq;
  int scan = 0;
  double cmd_steering_deg = 0.0;
  double cmd_curvature_1pm = 0.0;
  double car_heading_change_deg = 0.0;
  double car_curvature_1pm = 0.0;
  bool ok = false;
};

std::vector<Row> run_sequence(const std::string& seq, const planner::Goal* fixed_goal) {
  const auto dir = test::data("semantickitti/sequences/" + seq);
  const auto poses = test::lidar_poses(dir);
  const auto map = config::load_label_map(test::source_dir() / "config/labels/semantickitti.yaml");
  const auto geom = GridGeometry::from_size(60.0, 0.51282);
  planner::Planner planner({}, geom);
  std::vector<Row> rows;
  double last_steer = 0.0;
  for (int i = 0; i < 10; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d", i);
    const auto pts = files::read_kitti_scan(dir / "velodyne" / (std::string(name) + ".bin"));
    const auto cls = files::read_label_classes(dir / "labels" / (std::string(name) + ".label"));
    const LabelGrid grid = test::grid_from_labels(pts, cls, map, geom);
    const test::CarMotion route = test::car_motion(poses, static_cast<std::size_t>(i), 25.0);
    const test::CarMotion next = test::car_motion(poses, static_cast<std::size_t>(i), 12.0);
    planner::PlanRequest req;
    req.goal = fixed_goal != nullptr ? *fixed_goal : planner::Goal::point(route.end.x(), route.end.y());
    req.last_steering_deg = last_steer;
    req.current_band = 1;
    planner::PlanResult r;
    planner.plan(grid, req, r);
    last_steer = r.steering_deg;
    rows.push_back({seq, i, r.steering_deg, r.curvature_1pm, next.heading_change_deg, next.curvature_1pm, r.ok});
  }
  return rows;
}

}  // namespace

TEST(PlannerSemanticKitti, CommandsFollowTheRoadTheCarDrove) {
  std::vector<Row> all;
  for (const char* seq : {"00", "01", "03", "04", "10"}) {
    const auto rows = run_sequence(seq, nullptr);
    all.insert(all.end(), rows.begin(), rows.end());
  }
  int turning = 0;
  int agree = 0;
  double sxy = 0, sxx = 0, syy = 0, sx = 0, sy = 0;
  for (const Row& r : all) {
    std::printf("seq %s scan %d: commanded %+6.2f deg (kappa %+.4f), car turns %+6.1f deg over 12 m (kappa %+.4f)\n",
                r.seq.c_str(), r.scan, r.cmd_steering_deg, r.cmd_curvature_1pm, r.car_heading_change_deg,
                r.car_curvature_1pm);
    EXPECT_TRUE(r.ok) << r.seq << "/" << r.scan << ": no admissible template on a road the car drove";
    if (std::abs(r.car_heading_change_deg) > 5.0) {
      ++turning;
      if ((r.cmd_curvature_1pm > 0) == (r.car_curvature_1pm > 0)) ++agree;
    } else if (std::abs(r.car_heading_change_deg) < 2.0) {
      // straight road: a gentle command only (the sharpest template is 30 deg)
      EXPECT_LT(std::abs(r.cmd_steering_deg), 6.0) << r.seq << "/" << r.scan;
    }
    sx += r.cmd_curvature_1pm;
    sy += r.car_curvature_1pm;
    sxx += r.cmd_curvature_1pm * r.cmd_curvature_1pm;
    syy += r.car_curvature_1pm * r.car_curvature_1pm;
    sxy += r.cmd_curvature_1pm * r.car_curvature_1pm;
  }
  const double n = static_cast<double>(all.size());
  const double corr = (sxy - sx * sy / n) / std::sqrt((sxx - sx * sx / n) * (syy - sy * sy / n));
  std::printf("turning scans %d, sign agreement %d, curvature correlation %.3f\n", turning, agree, corr);
  EXPECT_GE(turning, 15);  // sequences 01 and 10 turn right
  EXPECT_EQ(agree, turning);
  EXPECT_GT(corr, 0.8);
}

TEST(PlannerSemanticKitti, StraightAheadGoalKeepsToTheStraightRoads) {
  // With the configuration's default goal (heading 0) on the straight roads of sequences 03
  // and 04 the commands stay gentle and the planner always finds a way.
  const planner::Goal ahead = planner::Goal::heading(0.0);
  for (const char* seq : {"03", "04"}) {
    for (const Row& r : run_sequence(seq, &ahead)) {
      EXPECT_TRUE(r.ok) << seq << "/" << r.scan;
      EXPECT_LT(std::abs(r.cmd_steering_deg), 6.0) << seq << "/" << r.scan;
    }
  }
}
