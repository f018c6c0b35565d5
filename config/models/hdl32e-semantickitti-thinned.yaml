# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,
# thesis eq. 4.4, or a mixture of such Gaussians where a label lists one; unmeasured: the
# share of the label's training cells without each feature (features.unmeasured: marginal).
# Features are defined in docs/terrain.md (logs of metres where noted).
features: [roughness, height_difference, top_height, local_relief, area_relief, scanline_roughness]
labels:
  street:
    mean: [-6.05527401, -3.24001598, -2.54574561, -1.35704601, -3.05211711, -6.13229942]
    stddev: [0.711347401, 0.593836069, 0.664410233, 0.629841506, 0.906632543, 0.557562172]
    cells: 52393
    unmeasured: [0.180959284, 0.180959284, 0, 0, 0, 0.0661347881]
  rough:
    mean: [-5.97100306, -2.75777555, -2.02457356, -0.804095864, -2.62315917, -5.03232861]
    stddev: [1.12026167, 0.748931587, 0.958456814, 0.564638972, 0.888100207, 0.909391999]
    cells: 37781
    unmeasured: [0.487546653, 0.487546653, 0, 0, 0, 0.288531274]
  obstacle:
    mean: [-2.28684521, -0.436567962, 0.279595286, 0.0283327643, -0.919296384, -5.61518908]
    stddev: [2.00755239, 1.40588617, 1.04387283, 0.880481899, 1.01425219, 1.1871258]
    cells: 50051
    unmeasured: [0.548520505, 0.548520505, 0, 0, 0, 0.423687845]
training:
  scans: 50
  label_map: semantickitti
  min_purity: 0
