<?xml version="1.0"?>
<!--
  KUKA KR 16-2, written for thermoplan from the published figures (DESIGN.md, Applied Optics
  57(18) D123). All frames coincide with the world axes at q = 0 (arm stretched along +x).

  Kinematics (parent -> child origin, m; axis in the child frame):
    A1 (0, 0, 0.675)      axis -z      limits +-185 deg    156 deg/s
    A2 (0.26, 0, 0)       axis +y      -155 .. 35 deg      156 deg/s
    A3 (0.68, 0, 0)       axis +y      -130 .. 154 deg     156 deg/s
    A4 (0.67, 0, -0.035)  axis -x      +-350 deg           330 deg/s
    A5 (0, 0, 0)          axis +y      +-130 deg           330 deg/s
    A6 (0, 0, 0)          axis -x      +-350 deg           615 deg/s
    flange (0.158, 0, 0) fixed on link_6 (mounting face, DIN ISO 9409-1-A50)

  Collision geometry: the convex hulls of ROS-Industrial's KR 16-2 support package
  (ros-industrial/kuka_experimental @ e78bbd15edb2, kuka_kr16_support/meshes/kr16_2/collision,
  Apache-2.0, licence in meshes/kr16_2/LICENSE.txt), each in the frame of the URDF link of the
  same name (the support package's joint origins are the figures above). Extents (m):
    base_link  x -0.40 .. 0.28, y +-0.27, z 0 .. 0.40
    link_1     x -0.27 .. 0.39, y +-0.27, z -0.29 .. 0.17
    link_2     x -0.09 .. 0.77, y -0.28 .. -0.08, z +-0.11 (the arm runs beside the A2 axis)
    link_3     x -0.36 .. 0.40, y -0.12 .. 0.21, z -0.17 .. 0.12
    link_4     x -0.27 .. 0.06, r 0.077 (forearm, frame at the wrist centre)
    link_5     x -0.06 .. 0.15, y -0.09 .. 0.11, z +-0.06 (wrist housing)
    link_6     x 0.146 .. 0.158, r 0.039 (the flange disc)
  Effort limits are not published; the values below are placeholders (not used by planning).
  Masses are rough estimates (total ~235 kg per the data sheet), only for completeness.
-->
<robot name="kr16_2">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="70.0"/>
      <inertia ixx="2.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <collision name="base_link_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/base_link.stl"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0.08 0 -0.13" rpy="0 0 0"/>
      <mass value="70.0"/>
      <inertia ixx="2.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <collision name="link_1_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_1.stl"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.34 0 0" rpy="0 0 0"/>
      <mass value="45.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <collision name="link_2_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_2.stl"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0.06 0 -0.02" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.6" iyz="0" izz="0.6"/>
    </inertial>
    <collision name="link_3_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_3.stl"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="-0.32 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <collision name="link_4_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_4.stl"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <collision name="link_5_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_5.stl"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0.13 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <collision name="link_6_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/kr16_2/link_6.stl"/></geometry>
    </collision>
  </link>
  <link name="flange"/>

  <joint name="A1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.675" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.2288591161895095" upper="3.2288591161895095" velocity="2.722713633111154" effort="3000"/>
  </joint>
  <joint name="A2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.705260340591211" upper="0.6108652381980153" velocity="2.722713633111154" effort="3000"/>
  </joint>
  <joint name="A3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.68 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2689280275926285" upper="2.6878070480712677" velocity="2.722713633111154" effort="1500"/>
  </joint>
  <joint name="A4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.67 0 -0.035" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" velocity="5.759586531581287" effort="300"/>
  </joint>
  <joint name="A5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2689280275926285" upper="2.2689280275926285" velocity="5.759586531581287" effort="300"/>
  </joint>
  <joint name="A6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.1086523819801535" upper="6.1086523819801535" velocity="10.733774899765127" effort="150"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0.158 0 0" rpy="0 0 0"/>
  </joint>
</robot>
