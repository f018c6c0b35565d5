// Shared by the SemanticKITTI road-following test and the terraind_road_follow tool: the car's
// ground-truth motion (SemanticKITTI poses, lidar pose = Tr^-1 * P * Tr with Tr from
// calib.txt) and a terrain grid built from the labelled points.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/labels.hpp"

namespace terraind::test {

/// Scan k of a SemanticKITTI sequence folder (velodyne/NNNNNN.bin).
inline std::vector<Point> kitti_scan(const std::filesystem::path& seq, int k) {
  char name[32];
  std::snprintf(name, sizeof name, "velodyne/%06d.bin", k);
  return files::read_kitti_scan(seq / name);
}

/// Lidar poses of every scan of a sequence (in the frame of scan 0's camera).
inline std::vector<Eigen::Matrix4d> lidar_poses(const std::filesystem::path& seq) {
  Eigen::Matrix4d tr = Eigen::Matrix4d::Identity();
  bool have_tr = false;
  std::ifstream calib(seq / "calib.txt");
  for (std::string line; std::getline(calib, line);) {
    if (line.rfind("Tr:", 0) != 0) continue;
    std::istringstream in(line.substr(3));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) in >> tr(r, c);
    have_tr = static_cast<bool>(in);
  }
  if (!have_tr) throw std::runtime_error(seq.string() + "/calib.txt: no Tr line");
  const Eigen::Matrix4d tr_inv = tr.inverse();
  std::vector<Eigen::Matrix4d> out;
  std::ifstream poses(seq / "poses.txt");
  for (std::string line; std::getline(poses, line);) {
    std::istringstream in(line);
    Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) in >> p(r, c);
    if (!in) break;
    out.push_back(tr_inv * p * tr);
  }
  return out;
}

struct CarMotion {
  double heading_change_deg = 0.0;  ///< yaw change (left positive) over the stretch
  double distance_m = 0.0;          ///< path length driven
  double curvature_1pm = 0.0;       ///< heading change / distance
  Eigen::Vector3d end{0, 0, 0};     ///< where the car is at the end, in scan i's lidar frame
};

/// The car's motion from scan i until it has driven `dist_m` along its path.
inline CarMotion car_motion(const std::vector<Eigen::Matrix4d>& poses, std::size_t i, double dist_m) {
  CarMotion m;
  const Eigen::Matrix4d inv = poses[i].inverse();
  std::size_t j = i;
  while (j + 1 < poses.size() && m.distance_m < dist_m) {
    m.distance_m += (poses[j + 1].block<3, 1>(0, 3) - poses[j].block<3, 1>(0, 3)).norm();
    ++j;
  }
  const Eigen::Matrix4d rel = inv * poses[j];
  m.heading_change_deg = std::atan2(rel(1, 0), rel(0, 0)) * 180.0 / M_PI;
  m.curvature_1pm = m.distance_m > 0.0 ? (m.heading_change_deg * M_PI / 180.0) / m.distance_m : 0.0;
  m.end = rel.block<3, 1>(0, 3);
  return m;
}

/// A terrain grid from labelled points: per cell the labelled points below `max_z_m` (sensor
/// frame; drops canopy and overhangs the car passes under) vote; two or more Obstacle points
/// make an Obstacle cell, else the majority of Street and Rough, cells without points Unknown
/// unless filled from their neighbours (below).
inline LabelGrid grid_from_labels(const std::vector<Point>& pts, const std::vector<std::uint16_t>& cls,
                                  const terrain::LabelMap& map, const GridGeometry& g,
                                  double max_z_m = 0.5) {
  LabelGrid grid(g);
  std::vector<std::array<int, kNumTerrain>> votes(static_cast<std::size_t>(g.num_cells()), {0, 0, 0, 0});
  for (std::size_t k = 0; k < pts.size() && k < cls.size(); ++k) {
    if (pts[k].z_m > max_z_m) continue;
    const int t = map.of(cls[k]);
    if (t < 1) continue;
    int ix = 0;
    int iy = 0;
    if (!g.cell_of(pts[k].x_m, pts[k].y_m, ix, iy)) continue;
    ++votes[static_cast<std::size_t>(iy * g.cells + ix)][static_cast<std::size_t>(t)];
  }
  for (std::size_t c = 0; c < votes.size(); ++c) {
    const auto& v = votes[c];
    Terrain t = Terrain::Unknown;
    if (v[3] >= 2) t = Terrain::Obstacle;
    else if (v[1] > 0 && v[1] >= v[2]) t = Terrain::Street;
    else if (v[2] > 0) t = Terrain::Rough;
    grid.labels[c] = t;
  }
  // The classifier samples no-data cells near data (mrf.fill_radius_m, 2 m by default); do the
  // same for the gaps between laser rings: an Unknown cell takes the majority ground label of
  // the labelled cells within `fill_cells` (obstacles are never filled in).
  const int fill_cells = 2;
  const LabelGrid raw = grid;
  for (int iy = 0; iy < g.cells; ++iy) {
    for (int ix = 0; ix < g.cells; ++ix) {
      if (raw.at(ix, iy) != Terrain::Unknown) continue;
      int street = 0;
      int rough = 0;
      for (int dy = -fill_cells; dy <= fill_cells; ++dy) {
        for (int dx = -fill_cells; dx <= fill_cells; ++dx) {
          const int jx = ix + dx;
          const int jy = iy + dy;
          if (jx < 0 || jy < 0 || jx >= g.cells || jy >= g.cells) continue;
          street += raw.at(jx, jy) == Terrain::Street ? 1 : 0;
          rough += raw.at(jx, jy) == Terrain::Rough ? 1 : 0;
        }
      }
      if (street + rough > 0) grid.at(ix, iy) = street >= rough ? Terrain::Street : Terrain::Rough;
    }
  }
  return grid;
}

}  // namespace terraind::test
