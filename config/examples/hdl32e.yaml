# HDL-32E on a car roof (the default replay: ../shared/data/velodyne/pcap/hdl32e-monterey.pcap).
# Relative paths resolve against this file's directory.

lidar:
  sensor: hdl32e
  calibration: ../../../shared/data/velodyne/calibration/32db.yaml
  address: 0.0.0.0
  port: 2368
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 1.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  path: ../models/hdl64e-semantickitti.yaml

mrf:
  alpha: 0.4
  beta: 0.8
  sampler: production

pipeline:
  deadline_ms: 67

status:
  address: 127.0.0.1:8080

can:
  backend: log
  log_path: commands.log
