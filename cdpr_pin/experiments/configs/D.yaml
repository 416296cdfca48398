# Config D (thesis Fig. 3.9): the workspace centre plus 10 centres on the lower planes
# z = -1.2 m and z = -1.4 m (5 each; the second set rotated by 45 deg about the vertical).
name: D
description: workspace centre plus 10 centres on two lower horizontal planes, 2200 samples
robot: thesis
sampling_rate: 100.0        # [Hz] (thesis)
time_step: 0.001            # [s] simulation step
pause: 1.0                  # [s] gap in the log between swings (winches move)
excitation:
  free_velocity: [0.5, -0.4]  # initial roll and pitch rates [rad/s] (about 2 deg swings)
samples_per_swing: 200
centres:
  - [0.0, 0.0, -1.0, 0.0]
  - [0.0, 0.0, -1.2, 0.0]
  - [0.5, 0.3, -1.2, 0.0]
  - [-0.5, 0.3, -1.2, 0.0]
  - [-0.5, -0.3, -1.2, 0.0]
  - [0.5, -0.3, -1.2, 0.0]
  - [0.0, 0.0, -1.4, 0.0]
  - [0.6, 0.0, -1.4, 0.0]
  - [0.0, 0.4, -1.4, 0.0]
  - [-0.6, 0.0, -1.4, 0.0]
  - [0.0, -0.4, -1.4, 0.0]
sensors:
  encoders: incremental     # or absolute
  swivel_error: 0.008726646 # 0.5 deg [rad], uniform amplitude (thesis)
  length_error: 0.004       # [m], uniform amplitude of the winch-encoder length changes
  inclinometer_sd: 0.003490659  # 0.2 deg [rad], Gaussian standard deviation (thesis)
  winch_encoders: true
