# terraind configuration as installed for the systemd unit (<sysconfdir>/terraind/terraind.yaml).
# Edit for the vehicle: sensor, calibration file, mounting pose, CAN interface.
# Relative paths resolve against this file's directory. Reference: docs/configuration.md.

lidar:
  sensor: hdl32e
  calibration: ""          # db.xml or ROS yaml of this very sensor; empty = sensor defaults
  address: 0.0.0.0
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 1.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  # the HDL-32E model (as config/examples/hdl32e.yaml): trained on the SemanticKITTI scans
  # thinned to the HDL-32E's ring spacing, without intensity, which does not transfer
  # between sensors (docs/terrain.md, "The HDL-32E model"); the terrain sections below are
  # the ones it was evaluated with
  path: models/hdl32e-semantickitti-thinned.yaml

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
  # the first 100 scans try the sampler on one thread and on the pool, 50 each, and keep the
  # path that is faster at the 90th percentile on this computer (docs/mrf.md)
  pool_choose_scans: 50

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

# The unit grants CAP_SYS_NICE and CAP_IPC_LOCK for these.
threads:
  mlockall: true
  rx_priority: 60
  perception_priority: 50

status:
  address: 127.0.0.1:8080
  grid_publish_address: 127.0.0.1:8081

can:
  backend: socketcan
  interface: can0
  log_path: /var/lib/terraind/commands.log

log:
  level: info
