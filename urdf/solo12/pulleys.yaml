# Solo-12 quadruped (example-robot-data) hung from 4 cables by its base, legs locked
# folded. The platform frame P is the URDF root link `base_link`; mass, COG and inertia
# come from the URDF (all links lumped onto the base by locking the joints).
name: solo12
urdf: example-robot-data://solo_description/robots/solo12.urdf
orientation: rpy
controlled: [x, y, z, yaw]
home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
locked_joints:
  FL_HFE: 0.8
  FL_KFE: -1.6
  FR_HFE: 0.8
  FR_KFE: -1.6
  HL_HFE: -0.8
  HL_KFE: 1.6
  HR_HFE: -0.8
  HR_KFE: 1.6
cables:
  - name: front_left
    anchor: {parent_frame: base_link, position: [0.19, 0.1, 0.04]}
    pulley_point: [1.2, 0.9, 0.0]
    radius: 0.025
    axes: {x: [-0.8, -0.6, 0.0], y: [-0.6, 0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: front_right
    anchor: {parent_frame: base_link, position: [0.19, -0.1, 0.04]}
    pulley_point: [1.2, -0.9, 0.0]
    radius: 0.025
    axes: {x: [-0.8, 0.6, 0.0], y: [0.6, 0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: hind_right
    anchor: {parent_frame: base_link, position: [-0.19, -0.1, 0.04]}
    pulley_point: [-1.2, -0.9, 0.0]
    radius: 0.025
    axes: {x: [0.8, 0.6, 0.0], y: [0.6, -0.8, 0.0], z: [0.0, 0.0, -1.0]}
  - name: hind_left
    anchor: {parent_frame: base_link, position: [-0.19, 0.1, 0.04]}
    pulley_point: [-1.2, 0.9, 0.0]
    radius: 0.025
    axes: {x: [0.8, -0.6, 0.0], y: [-0.6, -0.8, 0.0], z: [0.0, 0.0, -1.0]}
