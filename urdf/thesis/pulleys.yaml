# The thesis robot: Tables 3.1 (pulley points D_i, radii, anchors) and 3.2 (pulley axes).
# Axes are printed to 3 decimals in the thesis; they are re-orthonormalized on load
# (nearest rotation), within `axes_tolerance`.
name: thesis
urdf: platform.urdf
orientation: rpy
gravity: [0.0, 0.0, -9.81]
controlled: [x, y, z, yaw]
axes_tolerance: 0.01
home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
cables:
  - name: cable_1
    anchor_frame: anchor_1
    pulley_point: [1.5, 1.0, 0.0]
    radius: 0.0
    axes:
      x: [-0.018, 1.000, 0.018]
      y: [0.013, 0.018, -1.000]
      z: [-1.000, -0.018, -0.013]
  - name: cable_2
    anchor_frame: anchor_2
    pulley_point: [1.5, -1.0, 0.0]
    radius: 0.0
    axes:
      x: [-1.000, 0.005, -0.006]
      y: [0.005, -0.028, -1.000]
      z: [-0.006, -1.000, 0.028]
  - name: cable_3
    anchor_frame: anchor_3
    pulley_point: [-1.5, -1.0, 0.0]
    radius: 0.0
    axes:
      x: [0.006, -1.000, 0.006]
      y: [-0.014, -0.006, -1.000]
      z: [1.000, 0.006, -0.014]
  - name: cable_4
    anchor_frame: anchor_4
    pulley_point: [-1.5, 1.0, 0.0]
    radius: 0.0
    axes:
      x: [1.000, -0.020, -0.019]
      y: [-0.020, -0.010, -1.000]
      z: [0.019, 1.000, -0.010]
