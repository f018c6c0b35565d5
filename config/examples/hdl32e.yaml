# HDL-32E on a car roof (the default replay: ../shared/data/velodyne/pcap/hdl32e-monterey.pcap).
# Mounting height 2.24 m: the ground plane fitted below the sensor in that capture
# (docs/ingestion.md).
# Relative paths resolve against this file's directory.

lidar:
  sensor: hdl32e
  calibration: ../../../shared/data/velodyne/calibration/32db.yaml
  address: 0.0.0.0
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 2.24, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}
  # The vehicle's own returns (sensor frame): both HDL-32E captures (hdl32e-monterey,
  # hdl32e-example) hold 200-275 returns per revolution at x -1.54..-1.07 m, y -0.53..0.53 m,
  # z -0.82..-0.61 m, the same in every revolution and nothing else within 2.2 m: part of the
  # roof behind the sensor, 1.5 m above the road. The box is their extent plus ~0.1 m.
  self_filter: {x_min_m: -1.65, x_max_m: -1.0, y_min_m: -0.65, y_max_m: 0.65, z_min_m: -0.9, z_max_m: -0.5}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  # trained on the SemanticKITTI scans thinned to the HDL-32E's ring spacing, no intensity (it
  # does not transfer between sensors); docs/terrain.md, "The HDL-32E model"
  path: ../models/hdl32e-semantickitti-thinned.yaml

# Per-cell features and the per-point ground rule (docs/terrain.md). The model file names
# the features it was trained on; `set` is what `terraind train` learns.
features:
  # the geometric features plus the scan-line roughness (measured along each laser's returns;
  # on the thinned scans Street P/R 0.722/0.900 -> 0.781/0.941, Rough 0.711/0.536 ->
  # 0.802/0.647 leave-one-sequence-out, docs/terrain.md)
  set: [roughness, height_difference, top_height, local_relief, area_relief, scanline_roughness]
  min_points: 1
  shape_min_points: 5
  ground_radius_m: 5.0
  ground_seed_m: 0.1
  ground_step_m: 0.2
  point_ground_m: 0.15
  plane_ground_m: 0.08
  # points of a Street / Rough cell this far above the cell's ground are Obstacle points
  # (trunks, bush tops; tall grass stays below)
  point_obstacle_m: 0.3
  # a cell holding a point this far above its ground is Obstacle, whatever its features
  cell_obstacle_m: 0     # off: no labelled HDL-32E scans to set it on (docs/terrain.md)

# MRF (eq. 4.3-4.5): alpha as in the thesis; beta 0.4 (the thesis' 0.8 smooths away the
# sparse far cells; see docs/terrain.md for the comparison).
mrf:
  alpha: 0.4
  beta: 0.4
  sampler: production
  sweeps: 20
  t_start: 1.0
  cooling: 0.85
  t_end: 0.05
  fill_radius_m: 2.0
  # the blind zone stays Unknown instead of being filled from the cells around it
  # (2.24 m mount, lowest laser -30.67 deg: no beam reaches the ground within 3.8 m)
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
  # The ICP starts from the previous scan pair's motion; with an IMU and / or GPS on a serial
  # port, `guess: ekf` starts it from the EKF's motion instead (docs/egomotion.md):
  guess: previous
  # imu: {device: /dev/serial/by-id/usb-Xsens_MTi-G-710-if00, baud: 115200, mount_rpy_deg: [0, 0, 0]}
  # gps: {device: /dev/serial/by-id/usb-u-blox_GNSS_receiver-if00, baud: 9600, uere_m: 3.0}
  # (a device lost while running is opened again once a second; `required: false` also
  # lets the daemon start without it)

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
