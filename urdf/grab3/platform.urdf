<?xml version="1.0"?>
<!--
  GRAB: the University of Bologna's 3-cable under-actuated prototype.
  Source: the calibrated numbers of IRMA-LAB/cdpr_matlab, config/Grab_prototype_33.json,
  commit 140c33b5b9572cd4d0fcfd893ec3c11f332b974e (no license file in that repository: only
  the numbers are used, with this citation). The active actuators 0, 4, 6 -> anchor_1..3
  (winch.pos_PA_loc); the other five actuators of the file are inactive duplicates.
  platform: mass, pos_PG_loc (COG in P), inertia_mat_G_loc (about the COG, P axes).
-->
<robot name="grab3_platform">
  <link name="platform">
    <inertial>
      <origin xyz="-0.0142539991391002 -0.00172349210806806 0.17325446080095599" rpy="0 0 0"/>
      <mass value="8.0063999999999993"/>
      <inertia ixx="0.13874380154514299" ixy="0.0015712223121102499" ixz="0.0013713883738569099" iyy="0.13057716640880801" iyz="0.00091921925777999601" izz="0.22052824868167201"/>
    </inertial>
  </link>
  <link name="anchor_1"/>
  <joint name="anchor_1_joint" type="fixed">
    <parent link="platform"/><child link="anchor_1"/>
    <origin xyz="-0.15042613607206801 -0.23663878007414499 0.26168476687367698" rpy="0 0 0"/>
  </joint>
  <link name="anchor_2"/>
  <joint name="anchor_2_joint" type="fixed">
    <parent link="platform"/><child link="anchor_2"/>
    <origin xyz="0.25828533433092399 -0.0015756866957620901 0.26144660743489001" rpy="0 0 0"/>
  </joint>
  <link name="anchor_3"/>
  <joint name="anchor_3_joint" type="fixed">
    <parent link="platform"/><child link="anchor_3"/>
    <origin xyz="-0.15068853868202001 0.238102702737854 0.26141071247596398" rpy="0 0 0"/>
  </joint>
</robot>
