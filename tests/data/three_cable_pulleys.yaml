# A 3-cable robot on the thesis platform URDF (urdf/thesis/platform.urdf; load it with
# cdpr_pin.load_robot(<thesis URDF>, this file)). Pulleys on a triangle at z = 0, swivel axes
# vertical (z_i down), x_i horizontal towards the centre. Controlled coordinates: x, y, z;
# free: roll, pitch, yaw.
name: three_cable
orientation: rpy
controlled: [x, y, z]
home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
cables:
  - name: cable_1
    anchor_frame: anchor_1
    pulley_point: [1.5, 1.0, 0.0]
    radius: 0.0
    axes: {x: [-0.83205, -0.5547, 0.0], y: [-0.5547, 0.83205, 0.0], z: [0.0, 0.0, -1.0]}
  - name: cable_2
    anchor_frame: anchor_2
    pulley_point: [1.5, -1.0, 0.0]
    radius: 0.0
    axes: {x: [-0.83205, 0.5547, 0.0], y: [0.5547, 0.83205, 0.0], z: [0.0, 0.0, -1.0]}
  - name: cable_3
    anchor: {parent_frame: platform, position: [-0.10, 0.0, 0.15]}
    pulley_point: [-1.5, 0.0, 0.0]
    radius: 0.0
    axes: {x: [1.0, 0.0, 0.0], y: [0.0, -1.0, 0.0], z: [0.0, 0.0, -1.0]}
