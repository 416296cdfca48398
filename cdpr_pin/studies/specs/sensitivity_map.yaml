# Sensitivity and accuracy map of the thesis robot (thesis Sec. 4.2.2) on a 1e6-point grid
# of controlled coordinates (100 x 100 x 100 in x, y, z; yaw 0) of statics.default_box,
# in 50 chunks of 20,000 points: each task solves the static workspace of its chunk and maps
# the feasible points (lengths measured, 20 mm and 0.2 deg bounds). Points land in
# DIR/points/<task id>.parquet (read them with cdpr_pin.studies.read_points).
# Run: cdpr study sensitivity_map --out DIR --workers 2
name: sensitivity_map
kind: sensitivity_map
description: thesis robot, 1e6 grid points, lengths measured, 20 mm / 0.2 deg bounds
fixed:
  robot: thesis
  shape: [100, 100, 100, 1]
  chunk: 20000
  measurement_bound: 0.02       # [m]
  tilt_bound: 0.003490658504    # 0.2 deg [rad]
axes:
  measured: [lengths]
