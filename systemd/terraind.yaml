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
  path: models/hdl64e-semantickitti.yaml

pipeline:
  deadline_ms: 67

# The first 100 scans try the sampler on one thread and on the pool, 50 each, and keep the
# path that is faster at the 90th percentile on this computer (docs/mrf.md).
mrf:
  pool_choose_scans: 50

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
