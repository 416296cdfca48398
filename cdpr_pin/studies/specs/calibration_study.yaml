# The calibration study of docs/calibration_results.md (thesis Ch. 3): every algorithm on the
# simulated experiments P0, A, B, C, D, 10 seeds each, thesis noise model (0.5 deg uniform
# swivel, 4 mm uniform length changes, 0.2 deg Gaussian inclinometers, 100 Hz, N = 7).
# The thesis algorithms start, as in the thesis, 10 % off (l0 guess = 1.1 x true l0) with
# SciPy TRF limited to 30 evaluations; the improved ones start from the data-only guess.
# 7 variants x 5 configs x 10 seeds = 350 tasks. Run: cdpr study calibration_study --out DIR
name: calibration_study
kind: calibration
description: thesis experiments P0, A, B, C, D; every calibration method; 10 seeds
fixed:
  robot: thesis
  source: simulator
axes:
  config: [P0, A, B, C, D]
  seed: {range: [0, 10]}
  variant:   # each entry sets several parameters (label, method, encoders of the log, ...)
    - {label: incremental_swivel, method: incremental_swivel, encoders: incremental,
       guess_scale: 1.1, max_iterations: 30}
    - {label: absolute_swivel, method: absolute_swivel, encoders: absolute,
       guess_scale: 1.1, max_iterations: 30}
    - {label: swivel_inclinometer, method: swivel_inclinometer, encoders: incremental,
       guess_scale: 1.1, max_iterations: 30}
    - {label: ml_incremental, method: ml_incremental, encoders: incremental}
    - {label: ml_absolute, method: ml_absolute, encoders: absolute}
    - {label: ml_inclinometer, method: ml_inclinometer, encoders: incremental}
    - {label: ml_inclinometer_abs, method: ml_inclinometer, encoders: absolute}
