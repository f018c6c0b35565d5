# VLP-16 on a car roof, 1.73 m above the road: the mounting the VLP-16 model was trained and
# evaluated for (the SemanticKITTI scans thinned to the VLP-16's nine rings inside the HDL-64E's
# field of view; docs/terrain.md, "The VLP-16 model"). Mounted elsewhere, set lidar.mount,
# mrf.blind_radius_m and the self-filter box to the vehicle, and retrain (config/models/README.md).
# Replays ../shared/data/velodyne/pcap/vlp16-90deg.pcap, a VLP-16 indoors (nothing to drive on).
# Relative paths resolve against this file's directory.

lidar:
  sensor: vlp16
  calibration: ../../../shared/data/velodyne/calibration/VLP16db.yaml
  address: 0.0.0.0
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 1.73, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
  # The vehicle's own returns (sensor frame), e.g. a roof rack or the bonnet: measure them on a
  # capture of the vehicle and uncomment (docs/terrain.md, "Self-filter"):
  # self_filter: {x_min_m: -1.8, x_max_m: 2.7, y_min_m: -1.7, y_max_m: 1.6, z_min_m: -1.05, z_max_m: -0.35}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  # trained on the SemanticKITTI scans thinned to the VLP-16's ring spacing, no intensity
  path: ../models/vlp16-semantickitti-thinned.yaml

# Per-cell features and the per-point ground rule (docs/terrain.md), as hdl32e.yaml but for the
# sparser rings (leave-one-sequence-out on the thinned scans, docs/terrain.md "The VLP-16 model").
features:
  set: [roughness, height_difference, top_height, local_relief, area_relief, scanline_roughness]
  min_points: 1
  # the shape features (roughness, plane fit) only from 6 points up: Street P/R 0.730/0.936 at 5
  # -> 0.766/0.927, Rough R 0.538 -> 0.643
  shape_min_points: 6
  ground_radius_m: 5.0
  ground_seed_m: 0.1
  ground_step_m: 0.2
  point_ground_m: 0.15
  plane_ground_m: 0.08
  point_obstacle_m: 0.3
  # a cell holding a point 0.8 m above its ground is Obstacle (Obstacle R 0.864 -> 0.873)
  cell_obstacle_m: 0.8

# MRF (eq. 4.3-4.5): beta 0.2, half of hdl32e.yaml's: with nine rings most cells between them
# hold no data, and a stronger neighbourhood term spreads Street over Rough (beta 0.4: Street P
# 0.766 -> 0.714, Rough R 0.640 -> 0.566).
mrf:
  alpha: 0.4
  beta: 0.2
  sampler: production
  sweeps: 20
  t_start: 1.0
  cooling: 0.85
  t_end: 0.05
  fill_radius_m: 2.0
  # the blind zone stays Unknown instead of being filled from the cells around it
  # (1.73 m mount, lowest laser -15 deg: no beam reaches the ground within 6.4 m)
  blind_radius_m: 6.0
  seed: 1

# Egomotion (thesis 4.5): each scan registered against the previous one by 2D ICP on virtual
# scans; the classification of cells a scan does not see is carried over from the last five
# scans (docs/egomotion.md).
egomotion:
  source: icp
  carry_over: true
  carry_weight: 2.0
  carry_max_age_scans: 5
  guess: previous
  # imu: {device: /dev/serial/by-id/usb-Xsens_MTi-G-710-if00, baud: 115200, mount_rpy_deg: [0, 0, 0]}
  # gps: {device: /dev/serial/by-id/usb-u-blox_GNSS_receiver-if00, baud: 9600, uere_m: 3.0}
  # (a device lost while running is opened again once a second; `required: false` also
  # lets the daemon start without it)

# Moving vehicles and pedestrians (thesis ch. 5-6, docs/tracking.md).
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
