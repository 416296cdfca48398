<?xml version="1.0"?>
<!--
  Platform of the 4-cable UACDPR of the thesis (Tables 3.1 and 3.2).
  Link frame P = centre of gravity; mass 1 kg (thesis).
  Inertia: NOT given in the thesis. We choose a homogeneous box 0.20 x 0.30 x 0.30 m
  (x, y, z) of 1 kg about its centre: Ixx = m (0.3^2 + 0.3^2)/12 = 0.015,
  Iyy = Izz = m (0.2^2 + 0.3^2)/12 = 0.0108333 kg m^2.
  Anchors A_i are 0.15 m above the centre of gravity (Table 3.1).
-->
<robot name="thesis_platform">
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.0108333333" iyz="0" izz="0.0108333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.3"/></geometry>
      <material name="steel"><color rgba="0.6 0.65 0.7 1"/></material>
    </visual>
  </link>
  <link name="anchor_1"/>
  <link name="anchor_2"/>
  <link name="anchor_3"/>
  <link name="anchor_4"/>
  <joint name="anchor_1_joint" type="fixed">
    <parent link="platform"/><child link="anchor_1"/>
    <origin xyz="0.10 0.15 0.15" rpy="0 0 0"/>
  </joint>
  <joint name="anchor_2_joint" type="fixed">
    <parent link="platform"/><child link="anchor_2"/>
    <origin xyz="0.10 -0.15 0.15" rpy="0 0 0"/>
  </joint>
  <joint name="anchor_3_joint" type="fixed">
    <parent link="platform"/><child link="anchor_3"/>
    <origin xyz="-0.10 -0.15 0.15" rpy="0 0 0"/>
  </joint>
  <joint name="anchor_4_joint" type="fixed">
    <parent link="platform"/><child link="anchor_4"/>
    <origin xyz="-0.10 0.15 0.15" rpy="0 0 0"/>
  </joint>
</robot>
