# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,
# thesis eq. 4.4, or a mixture of such Gaussians where a label lists one; unmeasured: the
# share of the label's training cells without each feature (features.unmeasured: marginal).
# Features are defined in docs/terrain.md (logs of metres where noted).
features: [roughness, height_difference, top_height, local_relief, area_relief]
labels:
  street:
    mean: [-6.00559807, -3.16606116, -2.56083059, -1.14935613, -2.9691236]
    stddev: [0.873192072, 0.65320015, 0.592368901, 0.769285321, 0.847377181]
    cells: 124589
    unmeasured: [0.204937831, 0.204937831, 0, 0, 0]
  rough:
    mean: [-5.23634434, -2.50446415, -2.31686234, -0.710668564, -2.4582665]
    stddev: [1.45605242, 0.864575684, 0.719401836, 0.55495894, 0.694866478]
    cells: 92948
    unmeasured: [0.435641438, 0.435641438, 0, 0, 0]
  obstacle:
    mean: [-1.70765436, -0.0243690033, 0.290097743, -0.0475276262, -0.846817315]
    stddev: [1.25902104, 1.01714146, 1.05742323, 0.938829362, 0.823658824]
    cells: 72432
    unmeasured: [0.341437489, 0.341437489, 0, 0, 0]
training:
  scans: 50
  label_map: semantickitti
  min_purity: 0
