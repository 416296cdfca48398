# Imported by cdpr_pin.importers.caspr from the CASPR model 'IPAnema_1', cable set 'original'.
# Source: darwinlau/CASPR, data/model_config/models/SCDM/spatial_manipulators/IPAnema_1/
# IPAnema_1_bodies.xml and IPAnema_1_cables.xml
# (commits: tests/data/caspr/SOURCES.md in the cdpr_pin repository).
# CASPR is Copyright (c) 2017, Darwin Lau, BSD 3-Clause License: see LICENSE.CASPR here.
# Fully constrained, cable set 'original': pulleys at (+-2, +-1.5, 2) and
# (+-2, +-1.5, 0) m (a 4 x 3 x 2 m cube frame), platform anchors on a 0.12 m square.
# Mass 25 kg, COG [0.0, 0.0, 0.0] m in P (com_location);
# frame P = the CASPR joint frame of the link.
# Pulley axes: cdpr_pin.model.pulley_check.default_axes (r = 0: they change no length).
# Note: gravity 9.81 m/s^2 along -z (CASPR); pulley radii 0 (point to point)
name: ipanema8
urdf: platform.urdf
orientation: tait_bryan
gravity: [0.0, 0.0, -9.81]
home_pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
tension_limits: [0.0, 720.0]
cables:
- name: cable_1
  anchor_frame: anchor_1
  pulley_point: [-2.0, 1.5, 2.0]
  radius: 0.0
  axes:
    x: [-0.6, -0.8, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.8, -0.6, 0.0]
- name: cable_2
  anchor_frame: anchor_2
  pulley_point: [2.0, 1.5, 2.0]
  radius: 0.0
  axes:
    x: [-0.6, 0.8, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [-0.8, -0.6, 0.0]
- name: cable_3
  anchor_frame: anchor_3
  pulley_point: [2.0, -1.5, 2.0]
  radius: 0.0
  axes:
    x: [0.6, 0.8, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [-0.8, 0.6, 0.0]
- name: cable_4
  anchor_frame: anchor_4
  pulley_point: [-2.0, -1.5, 2.0]
  radius: 0.0
  axes:
    x: [0.6, -0.8, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.8, 0.6, 0.0]
- name: cable_5
  anchor_frame: anchor_5
  pulley_point: [-2.0, 1.5, 0.0]
  radius: 0.0
  axes:
    x: [0.6, 0.8, 0.0]
    y: [0.0, 0.0, 1.0]
    z: [0.8, -0.6, 0.0]
- name: cable_6
  anchor_frame: anchor_6
  pulley_point: [2.0, 1.5, 0.0]
  radius: 0.0
  axes:
    x: [0.6, -0.8, 0.0]
    y: [0.0, 0.0, 1.0]
    z: [-0.8, -0.6, 0.0]
- name: cable_7
  anchor_frame: anchor_7
  pulley_point: [2.0, -1.5, 0.0]
  radius: 0.0
  axes:
    x: [-0.6, -0.8, 0.0]
    y: [0.0, 0.0, 1.0]
    z: [-0.8, 0.6, 0.0]
- name: cable_8
  anchor_frame: anchor_8
  pulley_point: [-2.0, -1.5, 0.0]
  radius: 0.0
  axes:
    x: [-0.6, 0.8, 0.0]
    y: [0.0, 0.0, 1.0]
    z: [0.8, 0.6, 0.0]
