# RELLIS-3D class ids -> terrain labels (thesis 4.3.1). The sets the project's evaluation and
# ../shared/tools/score_terrain.py --dataset rellis use.
name: rellis3d
# asphalt 10, concrete 23
street: [10, 23]
# dirt 1, grass 3, water 6, puddle 31, mud 33
rough: [1, 3, 6, 31, 33]
# tree 4, pole 5, sky 7, vehicle 8, object 9, building 12, log 15, person 17, fence 18,
# bush 19, barrier 27, rubble 34
obstacle: [4, 5, 7, 8, 9, 12, 15, 17, 18, 19, 27, 34]
# void 0
ignore: [0]
default: obstacle
# bush: not scored point-wise
pointwise_ignore: [19]
