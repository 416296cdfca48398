# Second embedded robot: swivel axes vertical (pointing down), pulley radii > 0,
# pulleys at two heights, anchors asymmetric, COG offset from P (see platform.urdf).
name: offset
urdf: platform.urdf
orientation: rpy
gravity: [0.0, 0.0, -9.81]
controlled: [x, y, z, yaw]
home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.03]  # yaw 0 is not feasible (cables nearly radial in plan)
cables:
  - name: cable_1
    anchor_frame: A1
    pulley_point: [1.2, 0.9, 0.0]
    radius: 0.03
    axes: {x: [-0.8, -0.6, 0.0], y: [-0.6, 0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: cable_2
    anchor_frame: A2
    pulley_point: [1.2, -0.9, 0.05]
    radius: 0.025
    axes: {x: [-0.8, 0.6, 0.0], y: [0.6, 0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: cable_3
    anchor_frame: A3
    pulley_point: [-1.2, -0.9, 0.0]
    radius: 0.04
    axes: {x: [0.8, 0.6, 0.0], y: [0.6, -0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: cable_4
    anchor_frame: A4
    pulley_point: [-1.2, 0.9, 0.05]
    radius: 0.02
    axes: {x: [0.8, -0.6, 0.0], y: [-0.6, -0.8, 0.0], z: [0.0, 0.0, -1.0]}
