<?xml version="1.0"?>
<!--
  A second test robot for cdpr_pin: pulley radii 0.02-0.04 m, anchors not symmetric,
  centre of gravity offset from the platform frame P (link origin).
  Platform: 2 kg, inertia of a 0.25 x 0.22 x 0.18 m box about the COG.
-->
<robot name="offset_platform">
  <link name="platform">
    <inertial>
      <origin xyz="0.01 -0.015 -0.06" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0134667" ixy="0.0005" ixz="-0.0003" iyy="0.0158167" iyz="0.0002" izz="0.0184833"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.25 0.22 0.18"/></geometry>
      <material name="orange"><color rgba="0.9 0.55 0.2 1"/></material>
    </visual>
  </link>
  <link name="A1"/>
  <link name="A2"/>
  <link name="A3"/>
  <link name="A4"/>
  <joint name="A1_joint" type="fixed">
    <parent link="platform"/><child link="A1"/><origin xyz="0.12 0.08 0.10" rpy="0 0 0"/>
  </joint>
  <joint name="A2_joint" type="fixed">
    <parent link="platform"/><child link="A2"/><origin xyz="0.12 -0.10 0.10" rpy="0 0 0"/>
  </joint>
  <joint name="A3_joint" type="fixed">
    <parent link="platform"/><child link="A3"/><origin xyz="-0.10 -0.08 0.12" rpy="0 0 0"/>
  </joint>
  <joint name="A4_joint" type="fixed">
    <parent link="platform"/><child link="A4"/><origin xyz="-0.12 0.10 0.10" rpy="0 0 0"/>
  </joint>
</robot>
