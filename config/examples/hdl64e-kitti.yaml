# HDL-64E as mounted on the KITTI car: 1.73 m above the ground, level.
# Used with the SemanticKITTI / KITTI odometry scans (replayed as points) and with
# HDL-64E packet captures. Relative paths resolve against this file's directory.

lidar:
  sensor: hdl64e
  calibration: ../../../shared/data/velodyne/calibration/64e_utexas.yaml
  address: 0.0.0.0
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 1.73, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
  # The car's own returns (sensor frame): the 50 SemanticKITTI scans hold 30-45 unlabeled
  # points per scan at x -1.7..2.6 m, y -1.6..1.5 m, z -0.94..-0.48 m (roof, body and bonnet,
  # 0.8-1.25 m above the road, inside the lidar's blind zone: no other return lies in that
  # x/y box); this box is their extent plus ~0.1 m (docs/terrain.md, "Self-filter").
  self_filter: {x_min_m: -1.8, x_max_m: 2.7, y_min_m: -1.7, y_max_m: 1.6, z_min_m: -1.05, z_max_m: -0.35}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  path: ../models/hdl64e-semantickitti.yaml

# Per-cell features and the per-point ground rule (docs/terrain.md). The model file names
# the features it was trained on; `set` is what `terraind train` learns.
features:
  # the six of the first tables plus scan-line roughness and cell intensity: chosen by
  # leave-one-sequence-out on the SemanticKITTI scans (docs/terrain.md, "Feature sets")
  set: [roughness, height_difference, top_height, area_intensity, local_relief, area_relief,
        scanline_roughness, intensity]
  min_points: 1
  # fewer points: roughness, height difference imputed (5 -> 6 with the Street offset 0.45 -> 0.1:
  # Street P/R 0.932/0.857 -> 0.935/0.863, leave-one-sequence-out, docs/terrain.md)
  shape_min_points: 6
  ground_radius_m: 5.0
  # seeds within 0.05 m of the local minimum (0.1: a verge's low vegetation seeds ground;
  # with the cell rule at 0.55 m and point_ground_m 0.12 Obstacle P/R 0.934/0.910 ->
  # 0.933/0.918 leave-one-sequence-out, docs/terrain.md)
  ground_seed_m: 0.05
  ground_step_m: 0.2
  # the grown ground climbs at most 0.2 m above its path's lower cone of slope 0.1 (a verge
  # of low vegetation or a guardrail is not ground; road grades are followed): Obstacle P/R
  # 0.933/0.918 -> 0.935/0.924 leave-one-sequence-out, docs/terrain.md
  ground_rise_m: 0.2
  ground_rise_slope: 0.1
  point_ground_m: 0.12
  plane_ground_m: 0.08
  # points of a Street / Rough cell this far above the cell's ground are Obstacle points
  # (trunks, bush tops; tall grass stays below)
  point_obstacle_m: 0.3
  # a cell holding a point this far above its ground is Obstacle, whatever its features
  cell_obstacle_m: 0.55  # with the self-filter above; without it the car body trips it (docs/terrain.md)
  # an Obstacle cell of the grown ground whose points lie within 5 cm of it is ground (flat
  # cells beside a wall or a car, Obstacle only by the neighbourhood term); the precision it
  # gives pays for the edge-cell rule, the cell beside an Obstacle holding a point 0.25 m up:
  # Obstacle P/R 0.935/0.924 -> 0.937/0.931 leave-one-sequence-out, docs/terrain.md
  flat_ground_m: 0.05
  edge_obstacle_m: 0.25
  # each label's density a mixture of 4 diagonal Gaussians (EM): roads, sidewalks, sparse
  # far cells and clamped features form separate clusters that one Gaussian blurs. With the
  # offsets below, Street P/R 0.935/0.860 -> 0.951/0.890, Rough 0.803/0.893 -> 0.845/0.919,
  # Obstacle 0.937/0.931 -> 0.937/0.936 leave-one-sequence-out (docs/terrain.md)
  train_components: 4

# MRF (eq. 4.3-4.5): alpha as in the thesis; beta 0.4 (the thesis' 0.8 smooths away the
# sparse far cells; see docs/terrain.md for the comparison).
mrf:
  alpha: 0.4
  beta: 0.4
  # Street's feature energy + 0.2: sparse far terrain cells whose densities read road go to
  # Rough; Obstacle's + 0.5: the mixture's Obstacle reaches into low terrain
  # (leave-one-sequence-out, docs/terrain.md)
  label_bias: [0.2, 0.0, 0.5]
  sampler: production
  sweeps: 20
  t_start: 1.0
  cooling: 0.85
  t_end: 0.05
  fill_radius_m: 2.0
  # the blind zone stays Unknown instead of being filled from the cells around it
  # (1.73 m mount, lowest laser -24.8 deg: no beam reaches the ground within 3.7 m)
  blind_radius_m: 3.5
  seed: 1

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

status:
  address: 127.0.0.1:8080

can:
  backend: log
  log_path: commands.log
