#!/bin/sh
# Retrains the shipped models (config/models/README.md) with the example configurations.
# Run from the repository root after building `terraind`.
set -e
B=build/daemon/terraind
K=../shared/data/semantickitti/sequences
R=../shared/data/rellis3d-00000
$B train --config config/examples/hdl64e-kitti.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $K/00 --sequence $K/01 --sequence $K/03 --sequence $K/04 --sequence $K/10 \
  --out config/models/hdl64e-semantickitti.yaml "$@"
$B train --config config/examples/hdl64e-kitti.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $K/00 --sequence $K/01 --sequence $K/03 --sequence $K/04 --sequence $K/10 \
  --set 'features.set=[roughness, height_difference, top_height, local_relief, area_relief]' \
  --set features.shape_min_points=5 --set features.train_components=1 \
  --set features.ground_seed_m=0.1 --set features.ground_rise_m=0 \
  --out config/models/hdl64e-semantickitti-geometry.yaml "$@"
$B train --config config/examples/rellis-os1.yaml --label-map config/labels/rellis3d.yaml \
  --scan $R/000104.bin --labels $R/000104.label --out config/models/os1-rellis.yaml "$@"
