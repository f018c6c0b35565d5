# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,
# thesis eq. 4.4. Features are defined in docs/terrain.md (logs of metres where noted).
features: [roughness, height_difference, top_height, local_relief, area_relief]
labels:
  street:
    mean: [-6.00559807, -3.16606116, -2.56067967, -1.14927733, -2.96821475]
    stddev: [0.873192072, 0.65320015, 0.592648745, 0.769323528, 0.847999036]
    cells: 124597
  rough:
    mean: [-5.23634434, -2.50446415, -2.31686234, -0.710668564, -2.4582665]
    stddev: [1.45605242, 0.864575684, 0.719401836, 0.55495894, 0.694866478]
    cells: 92948
  obstacle:
    mean: [-1.70765436, -0.0243690033, 0.290097445, -0.0475276262, -0.846813977]
    stddev: [1.25902104, 1.01714146, 1.05742323, 0.938829362, 0.823656678]
    cells: 72432
training:
  scans: 50
  label_map: semantickitti
  min_purity: 0
