# A small noise study (the worked example of docs/studies.md): how the l0 error of the
# ml_absolute calibration grows with the sensor noise, config B, 2 noise levels x 2 seeds.
# 4 tasks, about 10 s serially. Run: cdpr study noise_study --out DIR [--workers 2]
name: noise_study
kind: calibration
description: l0 error against the noise level (thesis noise model scaled), config B
fixed:
  robot: thesis
  config: B
  method: ml_absolute
  encoders: absolute
axes:
  noise_scale: [0.5, 2.0]
  seed: {range: [0, 2]}
