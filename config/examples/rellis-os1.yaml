# RELLIS-3D's Ouster OS1-64 on the Clearpath Warthog (off-road). Scans arrive as points
# (KITTI layout), so no Velodyne calibration is used. Relative paths resolve against this
# file's directory.

lidar:
  sensor: auto
  rpm: 600
  mount: {x_m: 0.0, y_m: 0.0, z_m: 0.9, roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 0.0}

grid:
  size_m: 60.0
  cell_m: 0.51282

model:
  path: ../models/os1-rellis.yaml

mrf:
  alpha: 0.4
  beta: 0.8
  sampler: production

pipeline:
  deadline_ms: 67

can:
  backend: log
  log_path: commands.log
