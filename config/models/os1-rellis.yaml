# terraind feature model: per-label Gaussian (mean, standard deviation) per feature,
# thesis eq. 4.4, or a mixture of such Gaussians where a label lists one; unmeasured: the
# share of the label's training cells without each feature (features.unmeasured: marginal).
# Features are defined in docs/terrain.md (logs of metres where noted).
features: [height_difference, top_height, area_intensity, local_relief, area_relief, scanline_roughness, intensity]
labels:
  street:
    mean: [-3.30657458, -2.68521428, 0.00234463951, -1.50851285, -3.21744895, -6.18808126, 0.00226852158]
    stddev: [0.462226182, 0.466943502, 0.00198197318, 0.312884539, 0.794731677, 0.71539408, 0.00196676957]
    cells: 1722
    unmeasured: [0.374564469, 0, 0, 0, 0, 0.210801393, 0]
  rough:
    mean: [-2.38622999, -2.10502648, 0.0040103863, -1.31698024, -2.54301763, -5.58776188, 0.00395605713]
    stddev: [0.878358006, 0.765323699, 0.00187745306, 0.503154755, 0.801635087, 0.791902065, 0.00204933039]
    cells: 796
    unmeasured: [0.219849244, 0, 0, 0, 0, 0.152010053, 0]
  obstacle:
    mean: [0.32158944, 0.50813359, 0.00114920433, 0.279364675, -0.644578636, -3.88625932, 0.00102558266]
    stddev: [0.91973573, 1.17441642, 0.00126474001, 0.745575428, 0.775674224, 1.51266837, 0.00120253803]
    cells: 1850
    unmeasured: [0.476216227, 0, 0, 0, 0, 0.569729745, 0]
# mean intensity of the training scans' points (features.intensity_mismatch: rescale)
intensity_scan_mean: 0.00400102185
training:
  scans: 1
  label_map: rellis3d
  min_purity: 0
