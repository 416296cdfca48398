# Unitree Go1 quadruped (example-robot-data) hung from 4 cables by its trunk, legs locked
# folded. The platform frame P is the URDF root link `base` (rigidly fixed to `trunk`);
# mass, COG and inertia come from the URDF (all links lumped onto the base by locking the
# joints). Pulleys: a 3.0 x 2.0 m frame at z = 0, swivel axes vertical (z_i down), x_i
# pointing horizontally towards the frame centre.
name: go1
urdf: example-robot-data://go1_description/urdf/go1.urdf
orientation: rpy
controlled: [x, y, z, yaw]
home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
locked_joints:
  FL_thigh_joint: 1.2
  FL_calf_joint: -2.4
  FR_thigh_joint: 1.2
  FR_calf_joint: -2.4
  RL_thigh_joint: 1.2
  RL_calf_joint: -2.4
  RR_thigh_joint: 1.2
  RR_calf_joint: -2.4
cables:
  - name: front_left
    anchor: {parent_frame: trunk, position: [0.17, 0.045, 0.057]}
    pulley_point: [1.5, 1.0, 0.0]
    radius: 0.025
    axes: {x: [-0.83205, -0.5547, 0.0], y: [-0.5547, 0.83205, 0.0], z: [0.0, 0.0, -1.0]}
  - name: front_right
    anchor: {parent_frame: trunk, position: [0.17, -0.045, 0.057]}
    pulley_point: [1.5, -1.0, 0.0]
    radius: 0.025
    axes: {x: [-0.83205, 0.5547, 0.0], y: [0.5547, 0.83205, 0.0], z: [0.0, 0.0, -1.0]}
  - name: rear_right
    anchor: {parent_frame: trunk, position: [-0.17, -0.045, 0.057]}
    pulley_point: [-1.5, -1.0, 0.0]
    radius: 0.025
    axes: {x: [0.83205, 0.5547, 0.0], y: [0.5547, -0.83205, 0.0], z: [0.0, 0.0, -1.0]}
  - name: rear_left
    anchor: {parent_frame: trunk, position: [-0.17, 0.045, 0.057]}
    pulley_point: [-1.5, 1.0, 0.0]
    radius: 0.025
    axes: {x: [0.83205, -0.5547, 0.0], y: [-0.5547, -0.83205, 0.0], z: [0.0, 0.0, -1.0]}
