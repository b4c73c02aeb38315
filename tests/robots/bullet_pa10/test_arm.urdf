<?xml version="1.0"?>
<!--
  A small 4-joint arm written only for the bullet_pa10 tests: base yaw (J1), shoulder pitch (J2,
  at the same point as J1's top), elbow pitch (J3) and wrist pitch (J4), a rod and a marker. It
  cannot hold a full orientation (4 joints), so the tests use it with ik.hold_orientation false.
  Masses are round numbers; inertias are those of the solid cylinders and sphere named.
-->
<robot name="test_arm">
  <material name="grey"><color rgba="0.5 0.5 0.55 1"/></material>
  <material name="white"><color rgba="1 1 1 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.08" length="0.3"/></geometry>
      <material name="grey"/></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.08" length="0.3"/></geometry></collision>
    <!-- 5 kg cylinder r 0.08 h 0.3 -->
    <inertial><origin xyz="0 0 0.15"/><mass value="5"/>
      <inertia ixx="0.0455" ixy="0" ixz="0" iyy="0.0455" iyz="0" izz="0.016"/></inertial>
  </link>
  <joint name="J1" type="revolute">
    <parent link="base"/><child link="turret"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" velocity="1.5" effort="100"/>
  </joint>
  <link name="turret">
    <!-- 2 kg sphere r 0.07 at the shoulder point -->
    <visual><geometry><sphere radius="0.07"/></geometry><material name="grey"/></visual>
    <collision><geometry><sphere radius="0.07"/></geometry></collision>
    <inertial><mass value="2"/><inertia ixx="0.00392" ixy="0" ixz="0" iyy="0.00392" iyz="0" izz="0.00392"/></inertial>
  </link>
  <joint name="J2" type="revolute">
    <parent link="turret"/><child link="upper"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.09" upper="2.09" velocity="1.5" effort="100"/>
  </joint>
  <link name="upper">
    <!-- 1.5 kg cylinder r 0.04 h 0.28, centred 0.2 above the shoulder -->
    <visual><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.04" length="0.28"/></geometry>
      <material name="grey"/></visual>
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.04" length="0.28"/></geometry></collision>
    <inertial><origin xyz="0 0 0.2"/><mass value="1.5"/>
      <inertia ixx="0.0104" ixy="0" ixz="0" iyy="0.0104" iyz="0" izz="0.0012"/></inertial>
  </link>
  <joint name="J3" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="1.5" effort="50"/>
  </joint>
  <link name="fore">
    <!-- 1 kg cylinder r 0.035 h 0.25, centred 0.175 above the elbow -->
    <visual><origin xyz="0 0 0.175"/><geometry><cylinder radius="0.035" length="0.25"/></geometry>
      <material name="grey"/></visual>
    <collision><origin xyz="0 0 0.175"/><geometry><cylinder radius="0.035" length="0.25"/></geometry></collision>
    <inertial><origin xyz="0 0 0.175"/><mass value="1"/>
      <inertia ixx="0.00551"  ixy="0" ixz="0" iyy="0.00551" iyz="0" izz="0.000613"/></inertial>
  </link>
  <joint name="J4" type="revolute">
    <parent link="fore"/><child link="hand"/><origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-2.09" upper="2.09" velocity="2" effort="20"/>
  </joint>
  <link name="hand">
    <!-- 0.3 kg rod r 0.01 h 0.08, centred 0.04 in front of the wrist -->
    <visual><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.01" length="0.08"/></geometry>
      <material name="grey"/></visual>
    <collision><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.01" length="0.08"/></geometry></collision>
    <inertial><origin xyz="0 0 0.045"/><mass value="0.3"/>
      <inertia ixx="0.000168" ixy="0" ixz="0" iyy="0.000168" iyz="0" izz="0.000015"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="hand"/><child link="tip"/><origin xyz="0 0 0.1"/>
  </joint>
  <link name="tip">
    <visual><geometry><sphere radius="0.012"/></geometry><material name="white"/></visual>
    <collision><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
</robot>
