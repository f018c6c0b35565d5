#!/bin/sh
# Retrains the shipped models (config/models/README.md) with the example configurations.
# Run from the repository root after building `terraind`. OUT (default config/models) is where
# the five files go, TERRAIND (default build/daemon/terraind) the binary that trains them; test
# ShippedModels.RetrainingReproducesThem runs this script into a scratch folder and compares.
set -e
B=${TERRAIND:-build/daemon/terraind}
O=${OUT:-config/models}
K=../shared/data/semantickitti/sequences
R=../shared/data/rellis3d-00000
$B train --config config/examples/hdl64e-kitti.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $K/00 --sequence $K/01 --sequence $K/03 --sequence $K/04 --sequence $K/10 \
  --out $O/hdl64e-semantickitti.yaml "$@"
$B train --config config/examples/hdl64e-kitti.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $K/00 --sequence $K/01 --sequence $K/03 --sequence $K/04 --sequence $K/10 \
  --set 'features.set=[roughness, height_difference, top_height, local_relief, area_relief]' \
  --set features.shape_min_points=5 --set features.train_components=1 \
  --set features.ground_seed_m=0.1 --set features.ground_rise_m=0 \
  --out $O/hdl64e-semantickitti-geometry.yaml "$@"
# HDL-32E: the same scans thinned to the HDL-32E's ring spacing (tests/eval/thin_rings.py),
# binned with the KITTI car's self-filter box and mounting height, classified as hdl32e.yaml
# classifies (docs/terrain.md, "The HDL-32E model").
T=$(mktemp -d)
/usr/bin/python3 tests/eval/thin_rings.py $T > /dev/null
$B train --config config/examples/hdl32e.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $T/00 --sequence $T/01 --sequence $T/03 --sequence $T/04 --sequence $T/10 \
  --set lidar.self_filter.x_min_m=-1.8 --set lidar.self_filter.x_max_m=2.7 \
  --set lidar.self_filter.y_min_m=-1.7 --set lidar.self_filter.y_max_m=1.6 \
  --set lidar.self_filter.z_min_m=-1.05 --set lidar.self_filter.z_max_m=-0.35 --set lidar.mount.z_m=1.73 \
  --out $O/hdl32e-semantickitti-thinned.yaml "$@"
rm -rf $T
# VLP-16: the same scans thinned to the VLP-16's rings; vlp16.yaml is mounted as the KITTI car's
# sensor (docs/terrain.md, "The VLP-16 model").
T=$(mktemp -d)
/usr/bin/python3 tests/eval/thin_rings.py --sensor vlp16 $T > /dev/null
$B train --config config/examples/vlp16.yaml --label-map config/labels/semantickitti.yaml \
  --sequence $T/00 --sequence $T/01 --sequence $T/03 --sequence $T/04 --sequence $T/10 \
  --out $O/vlp16-semantickitti-thinned.yaml "$@"
rm -rf $T
$B train --config config/examples/rellis-os1.yaml --label-map config/labels/rellis3d.yaml \
  --scan $R/000104.bin --labels $R/000104.label --out $O/os1-rellis.yaml "$@"
