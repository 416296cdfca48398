# Imported by cdpr_pin.importers.caspr from the CASPR model 'NIST_RoboCrane', cable set 'original'.
# Source: darwinlau/CASPR, data/model_config/models/SCDM/spatial_manipulators/NIST_ROBOCRANE/
# NIST_RoboCrane_bodies.xml and NIST_RoboCrane_cables.xml
# (commits: tests/data/caspr/SOURCES.md in the cdpr_pin repository).
# CASPR is Copyright (c) 2017, Darwin Lau, BSD 3-Clause License: see LICENSE.CASPR here.
# Suspended: 3 base points at z = 3 m on a 3.46 m radius, 2 cables each, to a platform
# triangle of radius 0.866 m.
# Mass 1 kg, COG [0.0, 0.0, 0.0] m in P (com_location);
# frame P = the CASPR joint frame of the link.
# Pulley axes: cdpr_pin.model.pulley_check.default_axes (r = 0: they change no length).
# Note: per-cable force limits differ ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0] .. [1000.0, 5000.0, 1000.0, 5000.0, 5000.0, 5000.0] N); tension_limits = [max force_min, min force_max] = [0.0, 1000.0]
# Note: gravity 9.81 m/s^2 along -z (CASPR); pulley radii 0 (point to point)
name: robocrane6
urdf: platform.urdf
orientation: tait_bryan
gravity: [0.0, 0.0, -9.81]
home_pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
tension_limits: [0.0, 1000.0]
cables:
- name: cable_1
  anchor_frame: anchor_1
  pulley_point: [-3.0, -1.7321, 3.0]
  radius: 0.0
  axes:
    x: [0.50001065036, -0.866019254709, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.866019254709, 0.50001065036, 0.0]
- name: cable_2
  anchor_frame: anchor_2
  pulley_point: [-3.0, -1.7321, 3.0]
  radius: 0.0
  axes:
    x: [0.50001065036, -0.866019254709, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.866019254709, 0.50001065036, 0.0]
- name: cable_3
  anchor_frame: anchor_3
  pulley_point: [3.0, -1.7321, 3.0]
  radius: 0.0
  axes:
    x: [0.50001065036, 0.866019254709, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [-0.866019254709, 0.50001065036, 0.0]
- name: cable_4
  anchor_frame: anchor_4
  pulley_point: [3.0, -1.7321, 3.0]
  radius: 0.0
  axes:
    x: [0.50001065036, 0.866019254709, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [-0.866019254709, 0.50001065036, 0.0]
- name: cable_5
  anchor_frame: anchor_5
  pulley_point: [0.0, 3.4642, 3.0]
  radius: 0.0
  axes:
    x: [-1.0, 0.0, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.0, -1.0, 0.0]
- name: cable_6
  anchor_frame: anchor_6
  pulley_point: [0.0, 3.4642, 3.0]
  radius: 0.0
  axes:
    x: [-1.0, 0.0, 0.0]
    y: [0.0, 0.0, -1.0]
    z: [0.0, -1.0, 0.0]
