# RELLIS-3D's Ouster OS1-64 on the Clearpath Warthog (off-road). Scans arrive as points
# (KITTI layout), so no Velodyne calibration is used. Relative paths resolve against this
# file's directory.

lidar:
  sensor: auto
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 0.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
  # The Warthog's own returns (sensor frame): RELLIS-3D 000104 holds 14,920 void points
  # within 3 m of the sensor, all ahead of it at x 0.6..1.85 m, y -2.0..0.56 m, z -0.72..0.56 m
  # (top and bottom rings; the ground starts 4 m out). The box is their cluster plus ~0.1 m;
  # it stops at y -1.8 so the person standing at y -2.0..-2.3 m stays in.
  self_filter: {x_min_m: 0.5, x_max_m: 1.95, y_min_m: -1.8, y_max_m: 0.7, z_min_m: -0.8, z_max_m: 0.65}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  path: ../models/os1-rellis.yaml

# Per-cell features and the per-point ground rule (docs/terrain.md). The model file names
# the features it was trained on; `set` is what `terraind train` learns.
features:
  # scan-line roughness and cell intensity in place of the plane-fit roughness: chosen on the
  # two half splits of RELLIS-3D 000104 (docs/terrain.md, "Feature sets")
  set: [height_difference, top_height, area_intensity, local_relief, area_relief,
        scanline_roughness, intensity]
  min_points: 1
  shape_min_points: 5
  ground_radius_m: 5.0
  ground_seed_m: 0.1
  ground_step_m: 0.2
  point_ground_m: 0.15
  plane_ground_m: 0      # off: the sloped-plane ground rule took tree-base points for ground
  # RELLIS-3D labels the floor under a canopy with the canopy's class: the ground-level points
  # of an Obstacle cell take the area's ground label only where 3 or more of its 8
  # neighbours are Street / Rough (a tree at the edge of a field, not inside the wood)
  point_ground_neighbours: 3
  # points of a Street / Rough cell this far above the cell's ground are Obstacle points
  # (trunk bases, undergrowth; the grass of these scans stays below; 0.2 -> 0.25 with the
  # edge rule at 0.25 m: half splits ground F1 0.9948 / 0.9520 -> 0.9959 / 0.9546)
  point_obstacle_m: 0.25
  # a cell holding a point this far above its ground is Obstacle, whatever its features
  cell_obstacle_m: 0.5   # with the self-filter above; without it the robot's frame trips it (docs/terrain.md)
  # a Street / Rough cell beside an Obstacle cell holding a point this far above its ground is
  # Obstacle: the edge cells of the wood and the bushes (half splits: y- -> y+ ground F1
  # 0.942 -> 0.952 at 0.3 m, 0.954 at 0.25 m, docs/terrain.md)
  edge_obstacle_m: 0.25

# MRF (eq. 4.3-4.5): alpha as in the thesis, beta 1.0 (the thesis' 0.8 and more: off-road
# surfaces come in larger patches than the KITTI verges; 0.8 -> 1.0: y- -> y+ Street R
# 0.748 -> 0.782, Rough P 0.665 -> 0.706; docs/terrain.md)
mrf:
  alpha: 0.4
  beta: 1.0
  # Street's feature energy raised by 0.4, a prior against Street: grass whose features read
  # nearly as smooth as concrete stays Rough (half splits summed, 12 seeds, with the runs below: Street P / R
  # 0.925 / 0.893 -> 0.939 / 0.864, Rough 0.789 / 0.790 -> 0.750 / 0.828; docs/terrain.md)
  label_bias: [0.4, 0.0, 0.0]
  sampler: production
  sweeps: 20
  t_start: 1.0
  cooling: 0.85
  t_end: 0.05
  fill_radius_m: 2.0
  # the blind zone stays Unknown instead of being filled from the cells around it
  # (0.9 m mount, lowest beam about -16.6 deg: no beam reaches the ground within 3.0 m)
  blind_radius_m: 3.0
  seed: 1
  # each cell takes the label most of nine annealing runs give it (seeds from mrf.seed): one
  # run's end state depends on its random stream by +-0.03 in Street / Rough on these scans,
  # the consensus by about a third of that (docs/terrain.md, "Consensus of runs"); the MRF
  # stage takes 4.3 ms instead of 0.5 ms per scan
  runs: 9

# Egomotion (thesis 4.5): each scan registered against the previous one by 2D ICP on virtual
# scans; the classification of cells a scan does not see (the blind zone round the vehicle,
# gaps behind obstacles) is carried over from the last five scans (docs/egomotion.md).
egomotion:
  source: icp
  carry_over: true
  carry_weight: 2.0
  carry_max_age_scans: 5

# Moving vehicles and pedestrians (thesis ch. 5-6, docs/tracking.md): tracked in the frame the
# egomotion carries on; their trails and predictions favour Street under them in the MRF
# (eq. 6.6-6.7). Replays write tracks.csv and draw tracks blue, predictions yellow.
tracking:
  enabled: true
  prior: true

pipeline:
  deadline_ms: 67

can:
  backend: log
  log_path: commands.log
