# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,
# thesis eq. 4.4, or a mixture of such Gaussians where a label lists one; unmeasured: the
# share of the label's training cells without each feature (features.unmeasured: marginal).
# Features are defined in docs/terrain.md (logs of metres where noted).
features: [roughness, height_difference, top_height, local_relief, area_relief, scanline_roughness]
labels:
  street:
    mean: [-6.1841588, -3.31880689, -2.64328003, -1.54081452, -3.0800848, -6.20743227]
    stddev: [0.614653528, 0.545320988, 0.557880878, 0.589850485, 0.948274195, 0.559058487]
    cells: 29603
    unmeasured: [0.275141031, 0.275141031, 0, 0, 0, 0.0781339705]
  rough:
    mean: [-6.08298111, -2.7711165, -2.11281681, -0.9402107, -2.6371758, -5.05710554]
    stddev: [1.06922829, 0.756342113, 0.938275039, 0.620989621, 0.973306119, 0.935515881]
    cells: 25578
    unmeasured: [0.585933208, 0.585933208, 0, 0, 0, 0.320822597]
  obstacle:
    mean: [-2.56163883, -0.638476253, 0.0725962669, -0.0632005483, -1.14998865, -5.72110653]
    stddev: [2.18306446, 1.4838165, 1.15621662, 0.914010286, 1.26600325, 1.16552734]
    cells: 40200
    unmeasured: [0.666218877, 0.666218877, 0, 0, 0, 0.443358213]
training:
  scans: 50
  label_map: semantickitti
  min_purity: 0
