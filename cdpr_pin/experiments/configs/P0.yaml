# Config P0 (thesis Sec. 3.1.2, Fig. 3.1): one swing about the workspace centre.
# Centres are controlled coordinates [x, y, z] [m], yaw [rad] of the thesis robot, inside
# statics.default_box (x in [-1, 1], y in [-0.6, 0.6], z in [-1.5, -0.5] m, yaw 0).
name: P0
description: one swing about the centre of the workspace, 500 samples
robot: thesis
sampling_rate: 100.0        # [Hz] (thesis)
time_step: 0.001            # [s] simulation step
pause: 1.0                  # [s] gap in the log between swings (winches move)
excitation:
  free_velocity: [0.5, -0.4]  # initial roll and pitch rates [rad/s] (about 2 deg swings)
samples_per_swing: 500
centres:
  - [0.0, 0.0, -1.0, 0.0]
sensors:
  encoders: incremental     # or absolute
  swivel_error: 0.008726646 # 0.5 deg [rad], uniform amplitude (thesis)
  length_error: 0.004       # [m], uniform amplitude of the winch-encoder length changes
  inclinometer_sd: 0.003490659  # 0.2 deg [rad], Gaussian standard deviation (thesis)
  winch_encoders: true
