<?xml version="1.0"?>
<!-- A small 6-DoF arm with a spherical wrist and two prismatic fingers, for the test that
     the robot is a config value (herd-sim). Primitive shapes only. -->
<robot name="six_dof">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.2"/></geometry></collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.08"/></geometry></collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.005"/>
    </inertial>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><box size="0.07 0.07 0.3"/></geometry></visual>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><box size="0.07 0.07 0.3"/></geometry></collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 0 0"/><geometry><box size="0.28 0.06 0.06"/></geometry></visual>
    <collision><origin xyz="0.2 0 0" rpy="0 0 0"/><geometry><box size="0.28 0.06 0.06"/></geometry></collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.05"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.05"/></geometry></collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.04"/></geometry></visual>
    <collision><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.04"/></geometry></collision>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><box size="0.05 0.16 0.04"/></geometry></visual>
    <collision><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><box size="0.05 0.16 0.04"/></geometry></collision>
  </link>
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.008 -0.025" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="4e-06" ixy="0" ixz="0" iyy="4e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual><origin xyz="0 0.008 -0.025" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.05"/></geometry></visual>
    <collision><origin xyz="0 0.008 -0.025" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.05"/></geometry></collision>
  </link>
  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.008 -0.025" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="4e-06" ixy="0" ixz="0" iyy="4e-06" iyz="0" izz="1e-06"/>
    </inertial>
    <visual><origin xyz="0 -0.008 -0.025" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.05"/></geometry></visual>
    <collision><origin xyz="0 -0.008 -0.025" rpy="0 0 0"/><geometry><box size="0.02 0.016 0.05"/></geometry></collision>
  </link>
  <link name="tcp"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="50" velocity="2.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="2.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="2.0"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" effort="50" velocity="2.0"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="2.0"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="hand"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="50" velocity="2.0"/>
  </joint>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="hand"/><child link="finger_left"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="hand"/><child link="finger_right"/>
    <origin xyz="0 0 -0.07" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="hand"/><child link="tcp"/>
    <origin xyz="0 0 -0.11" rpy="3.141592653589793 0 0"/>
  </joint>
</robot>
