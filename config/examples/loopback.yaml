# Everything on this machine: lidar UDP on 127.0.0.1, CAN frames to a log file, status
# endpoint on 127.0.0.1. Used by the end-to-end tests; ports and paths are overridden with
# --set (lidar.port, status.address, can.log_path).

lidar:
  sensor: hdl32e
  calibration: ../../../shared/data/velodyne/calibration/32db.yaml
  address: 127.0.0.1
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 1.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  path: ../models/hdl64e-semantickitti.yaml

mrf:
  sampler: production

pipeline:
  deadline_ms: 67

status:
  address: 127.0.0.1:18080
  grid_publish_address: 127.0.0.1:18081

can:
  backend: log
  log_path: loopback-commands.log   # tests override it with --set can.log_path=...
