# SemanticKITTI class ids -> terrain labels (thesis 4.3.1). The sets the project's evaluation
# and ../shared/tools/score_terrain.py --dataset kitti use.
name: semantickitti
# road 40, parking 44, sidewalk 48, other-ground 49, lane-marking 60
street: [40, 44, 48, 49, 60]
# terrain 72
rough: [72]
# car 10, bicycle 11, bus 13, motorcycle 15, on-rails 16, truck 18, other-vehicle 20,
# person 30, bicyclist 31, motorcyclist 32, building 50, fence 51, other-structure 52,
# vegetation 70, trunk 71, pole 80, traffic-sign 81, other-object 99,
# moving car 252, bicyclist 253, person 254, motorcyclist 255, on-rails 256, bus 257,
# truck 258, other-vehicle 259
obstacle: [10, 11, 13, 15, 16, 18, 20, 30, 31, 32, 50, 51, 52, 70, 71, 80, 81, 99,
           252, 253, 254, 255, 256, 257, 258, 259]
# unlabeled 0, outlier 1
ignore: [0, 1]
default: obstacle
# vegetation: not scored point-wise (the Patchwork++ protocol)
pointwise_ignore: [70]
