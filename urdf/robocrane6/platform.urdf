<?xml version="1.0"?>
<!--
  Imported by cdpr_pin.importers.caspr from the CASPR model 'NIST_RoboCrane', cable set 'original'.
  Source: darwinlau/CASPR, data/model_config/models/SCDM/spatial_manipulators/NIST_ROBOCRANE/
  NIST_RoboCrane_bodies.xml and NIST_RoboCrane_cables.xml
  (commits: tests/data/caspr/SOURCES.md in the cdpr_pin repository).
  CASPR is Copyright (c) 2017, Darwin Lau, BSD 3-Clause License: see LICENSE.CASPR here.
  Suspended: 3 base points at z = 3 m on a 3.46 m radius, 2 cables each, to a platform
  triangle of radius 0.866 m.
  Mass 1 kg, COG [0.0, 0.0, 0.0] m in P (com_location);
  frame P = the CASPR joint frame of the link.
  Pulley axes: cdpr_pin.model.pulley_check.default_axes (r = 0: they change no length).
  Note: per-cable force limits differ ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0] .. [1000.0, 5000.0, 1000.0, 5000.0, 5000.0, 5000.0] N); tension_limits = [max force_min, min force_max] = [0.0, 1000.0]
  Note: gravity 9.81 m/s^2 along -z (CASPR); pulley radii 0 (point to point)
-->
<robot name="robocrane6_platform">
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
  </link>
  <link name="anchor_1"/>
  <joint name="anchor_1_joint" type="fixed">
    <parent link="platform"/><child link="anchor_1"/>
    <origin xyz="0 -0.86599999999999999 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_2"/>
  <joint name="anchor_2_joint" type="fixed">
    <parent link="platform"/><child link="anchor_2"/>
    <origin xyz="-0.75 0.433 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_3"/>
  <joint name="anchor_3_joint" type="fixed">
    <parent link="platform"/><child link="anchor_3"/>
    <origin xyz="0 -0.86599999999999999 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_4"/>
  <joint name="anchor_4_joint" type="fixed">
    <parent link="platform"/><child link="anchor_4"/>
    <origin xyz="0.75 0.433 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_5"/>
  <joint name="anchor_5_joint" type="fixed">
    <parent link="platform"/><child link="anchor_5"/>
    <origin xyz="-0.75 0.433 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_6"/>
  <joint name="anchor_6_joint" type="fixed">
    <parent link="platform"/><child link="anchor_6"/>
    <origin xyz="0.75 0.433 0" rpy="0 0 0"/>
  </joint>
</robot>
