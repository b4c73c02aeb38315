<?xml version="1.0"?>
<!--
  A UR5-like 6-joint arm written for the bullet_pa10 tests of an arbitrary serial URDF: the
  UR5's joint layout, lengths (d1 0.089159, shoulder offset 0.13585, a2 0.425, elbow offset
  0.1197, a3 0.39225, d4 0.10915, d5 0.09465, d6 0.0823 m), link masses, joint limits (+-2 pi)
  and velocities, but primitive shapes and the inertias of the solid cylinders named, and no
  rotations in the joint frames: at zero the arm stands straight up. It ends in a bare tool
  flange, link tool0 (z along the flange axis), with no marker and no camera mount link: the
  backend adds the marker (tip_offset_mm, marker.radius_mm), the config names mount_link.
-->
<robot name="ur_arm">
  <material name="grey"><color rgba="0.62 0.64 0.68 1"/></material>
  <material name="dark"><color rgba="0.25 0.27 0.32 1"/></material>
  <link name="base_link">
    <!-- 4 kg cylinder r 0.075 h 0.089 on the floor -->
    <visual><origin xyz="0 0 0.0445" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.089"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.0445" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.089"/></geometry></collision>
    <inertial><origin xyz="0 0 0.0445" rpy="0 0 0"/><mass value="4"/>
      <inertia ixx="0.00826533" ixy="0" ixz="0" iyy="0.00826533" iyz="0" izz="0.01125"/></inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/><origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="150"/>
  </joint>
  <link name="shoulder_link">
    <!-- 3.7 kg housing along y (r 0.06, 0.19 long) out to the shoulder-lift axis -->
    <visual><origin xyz="0 0.065 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.06" length="0.19"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.065 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.06" length="0.19"/></geometry></collision>
    <inertial><origin xyz="0 0.065 0" rpy="1.5707963 0 0"/><mass value="3.7"/>
      <inertia ixx="0.0144608" ixy="0" ixz="0" iyy="0.0144608" iyz="0" izz="0.00666"/></inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/><origin xyz="0 0.13585 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="150"/>
  </joint>
  <link name="upper_arm_link">
    <!-- 8.393 kg tube r 0.045 along z between the shoulder and elbow housings (the elbow axis 0.425 up) -->
    <visual><origin xyz="0 0 0.2125" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.305"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.2125" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.305"/></geometry></collision>
    <inertial><origin xyz="0 0 0.2125" rpy="0 0 0"/><mass value="8.393"/>
      <inertia ixx="0.130581" ixy="0" ixz="0" iyy="0.130581" iyz="0" izz="0.00849791"/></inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/><origin xyz="0 -0.1197 0.425" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="150"/>
  </joint>
  <link name="forearm_link">
    <!-- 2.275 kg: elbow housing along y and a tube r 0.038, 0.39225 to wrist 1 -->
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.05" length="0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.05" length="0.12"/></geometry></collision>
    <visual><origin xyz="0 0 0.196" rpy="0 0 0"/><geometry><cylinder radius="0.038" length="0.29"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.196" rpy="0 0 0"/><geometry><cylinder radius="0.038" length="0.29"/></geometry></collision>
    <inertial><origin xyz="0 0 0.196" rpy="0 0 0"/><mass value="2.275"/>
      <inertia ixx="0.0299906" ixy="0" ixz="0" iyy="0.0299906" iyz="0" izz="0.00164255"/></inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/><origin xyz="0 0 0.39225" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="28"/>
  </joint>
  <link name="wrist_1_link">
    <!-- 1.219 kg housing along y (r 0.04, 0.11 long) -->
    <visual><origin xyz="0 0.025 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.04" length="0.11"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0.025 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.04" length="0.11"/></geometry></collision>
    <inertial><origin xyz="0 0.025 0" rpy="1.5707963 0 0"/><mass value="1.219"/>
      <inertia ixx="0.00171676" ixy="0" ixz="0" iyy="0.00171676" iyz="0" izz="0.0009752"/></inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/><origin xyz="0 0.093 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="28"/>
  </joint>
  <link name="wrist_2_link">
    <!-- 1.219 kg housing along z (r 0.04, 0.11 long) -->
    <visual><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.11"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.11"/></geometry></collision>
    <inertial><origin xyz="0 0 0.025" rpy="0 0 0"/><mass value="1.219"/>
      <inertia ixx="0.00171676" ixy="0" ixz="0" iyy="0.00171676" iyz="0" izz="0.0009752"/></inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/><origin xyz="0 0 0.09465" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" velocity="3.15" effort="28"/>
  </joint>
  <link name="wrist_3_link">
    <!-- 0.1879 kg: the last wrist housing ending in the tool flange (r 0.0375) 0.0823 along y -->
    <visual><origin xyz="0 0.04115 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0375" length="0.0823"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.04115 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0375" length="0.0823"/></geometry></collision>
    <inertial><origin xyz="0 0.04115 0" rpy="1.5707963 0 0"/><mass value="0.1879"/>
      <inertia ixx="0.000172117" ixy="0" ixz="0" iyy="0.000172117" iyz="0" izz="0.000132117"/></inertial>
  </link>
  <!-- the tool flange's face, its z along the flange axis (wrist_3's y) -->
  <joint name="flange_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/><origin xyz="0 0.0823 0" rpy="-1.5707963 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
