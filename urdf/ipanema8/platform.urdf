<?xml version="1.0"?>
<!--
  Imported by cdpr_pin.importers.caspr from the CASPR model 'IPAnema_1', cable set 'original'.
  Source: darwinlau/CASPR, data/model_config/models/SCDM/spatial_manipulators/IPAnema_1/
  IPAnema_1_bodies.xml and IPAnema_1_cables.xml
  (commits: tests/data/caspr/SOURCES.md in the cdpr_pin repository).
  CASPR is Copyright (c) 2017, Darwin Lau, BSD 3-Clause License: see LICENSE.CASPR here.
  Fully constrained, cable set 'original': pulleys at (+-2, +-1.5, 2) and
  (+-2, +-1.5, 0) m (a 4 x 3 x 2 m cube frame), platform anchors on a 0.12 m square.
  Mass 25 kg, COG [0.0, 0.0, 0.0] m in P (com_location);
  frame P = the CASPR joint frame of the link.
  Pulley axes: cdpr_pin.model.pulley_check.default_axes (r = 0: they change no length).
  Note: gravity 9.81 m/s^2 along -z (CASPR); pulley radii 0 (point to point)
-->
<robot name="ipanema8_platform">
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="25"/>
      <inertia ixx="14" ixy="0" ixz="0" iyy="14" iyz="0" izz="14"/>
    </inertial>
  </link>
  <link name="anchor_1"/>
  <joint name="anchor_1_joint" type="fixed">
    <parent link="platform"/><child link="anchor_1"/>
    <origin xyz="-0.059999999999999998 0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_2"/>
  <joint name="anchor_2_joint" type="fixed">
    <parent link="platform"/><child link="anchor_2"/>
    <origin xyz="0.059999999999999998 0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_3"/>
  <joint name="anchor_3_joint" type="fixed">
    <parent link="platform"/><child link="anchor_3"/>
    <origin xyz="0.059999999999999998 -0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_4"/>
  <joint name="anchor_4_joint" type="fixed">
    <parent link="platform"/><child link="anchor_4"/>
    <origin xyz="-0.059999999999999998 -0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_5"/>
  <joint name="anchor_5_joint" type="fixed">
    <parent link="platform"/><child link="anchor_5"/>
    <origin xyz="-0.059999999999999998 0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_6"/>
  <joint name="anchor_6_joint" type="fixed">
    <parent link="platform"/><child link="anchor_6"/>
    <origin xyz="0.059999999999999998 0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_7"/>
  <joint name="anchor_7_joint" type="fixed">
    <parent link="platform"/><child link="anchor_7"/>
    <origin xyz="0.059999999999999998 -0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
  <link name="anchor_8"/>
  <joint name="anchor_8_joint" type="fixed">
    <parent link="platform"/><child link="anchor_8"/>
    <origin xyz="-0.059999999999999998 -0.059999999999999998 0" rpy="0 0 0"/>
  </joint>
</robot>
