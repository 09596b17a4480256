<?xml version="1.0"?>
<!--
  herd: a 7-DoF arm with a parallel two-finger gripper, written for this project.

  Kinematics, joint limits, velocity limits and link masses are those of the Franka Emika
  Panda (facts listed in the project's reference notes). Geometry is NOT the Panda's mesh:
  every collision and visual shape is a primitive (cylinder / box) that rapier3d-urdf maps
  directly. Inertias are those of solid cylinders / boxes enclosing each link.

  Frames:
    panda_link0  arm base (z up), fixed to the world by the simulator.
    panda_link8  flange, 0.107 m along link7 z.
    panda_hand   fixed on the flange, rotated -pi/4 about the flange z.
    panda_tcp    tool centre point, 0.1034 m along the hand z (between the finger pads).
  Fingers: panda_finger_joint1 moves panda_leftfinger along +y of the hand,
  panda_finger_joint2 moves panda_rightfinger along -y (mimics joint1). Each finger pad's
  inner face sits at |y| = finger joint position, so the opening is 2 q_finger (0 .. 0.08 m)
  and the two pads touch when closed.
  Collision shapes are coaxial with the joint axes where possible so that adjacent links
  overlap little; the simulator disables contacts between adjacent links.
-->
<robot name="panda">

  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1"/></material>

  <!-- ================= links ================= -->

  <link name="panda_link0">
    <inertial>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <mass value="2.92"/>
      <inertia ixx="1.068e-02" ixy="0" ixz="0" iyy="1.068e-02" iyz="0" izz="1.183e-02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.14"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.14"/></geometry>
    </collision>
  </link>

  <!-- link1: the vertical column between the base (z 0.14) and the shoulder housing. -->
  <link name="panda_link1">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="2.79"/>
      <inertia ixx="1.964e-02" ixy="0" ixz="0" iyy="1.964e-02" iyz="0" izz="7.847e-03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1325" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.115"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1325" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.115"/></geometry>
    </collision>
  </link>

  <!-- link2: shoulder housing (coaxial with joint2) and the lower half of the upper arm (-y). -->
  <link name="panda_link2">
    <inertial>
      <origin xyz="0 -0.07 0" rpy="0 0 0"/>
      <mass value="2.54"/>
      <inertia ixx="1.971e-02" ixy="0" ixz="0" iyy="6.223e-03" iyz="0" izz="1.971e-02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="0 -0.1375 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.125"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.1375 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.125"/></geometry>
    </collision>
  </link>

  <!-- link3: upper half of the upper arm, below the elbow. -->
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.02 0 -0.05" rpy="0 0 0"/>
      <mass value="2.25"/>
      <inertia ixx="1.356e-02" ixy="0" ixz="0" iyy="1.356e-02" iyz="0" izz="5.513e-03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.09"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.09"/></geometry>
    </collision>
  </link>

  <!-- link4: elbow housing (coaxial with joint4) and the stub of the forearm (+y, offset -x). -->
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.04 0.05 0" rpy="0 0 0"/>
      <mass value="2.20"/>
      <inertia ixx="1.326e-02" ixy="0" ixz="0" iyy="5.390e-03" iyz="0" izz="1.326e-02"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.09 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.08"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.09 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.08"/></geometry>
    </collision>
  </link>

  <!-- link5: the forearm, below the wrist (-z). -->
  <link name="panda_link5">
    <inertial>
      <origin xyz="0 0 -0.18" rpy="0 0 0"/>
      <mass value="2.29"/>
      <inertia ixx="1.959e-02" ixy="0" ixz="0" iyy="1.959e-02" iyz="0" izz="4.838e-03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.145"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.145"/></geometry>
    </collision>
  </link>

  <!-- link6: wrist housing (coaxial with joint6). -->
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <mass value="1.35"/>
      <inertia ixx="2.852e-03" ixy="0" ixz="0" iyy="4.306e-03" iyz="0" izz="4.306e-03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- link7: the last wrist segment (coaxial with joint7), ending 12 mm short of the flange. -->
  <link name="panda_link7">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="0.36"/>
      <inertia ixx="6.570e-04" ixy="0" ixz="0" iyy="6.570e-04" iyz="0" izz="4.500e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- flange frame: empty, massless. -->
  <link name="panda_link8"/>

  <!-- hand: a box 6 cm (x) by 20 cm (y, the finger travel direction) by 5.6 cm (z). -->
  <link name="panda_hand">
    <inertial>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="2.652e-03" ixy="0" ixz="0" iyy="4.380e-04" iyz="0" izz="2.652e-03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.06 0.20 0.056"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.06 0.20 0.056"/></geometry>
    </collision>
  </link>

  <!-- fingers: a pad 2.2 cm wide (x), 1.6 cm thick (y), 5.4 cm long (z); inner face at y = 0. -->
  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0.008 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="3.965e-06" ixy="0" ixz="0" iyy="4.250e-06" iyz="0" izz="9.250e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0.008 0.027" rpy="0 0 0"/>
      <geometry><box size="0.022 0.016 0.054"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.008 0.027" rpy="0 0 0"/>
      <geometry><box size="0.022 0.016 0.054"/></geometry>
    </collision>
  </link>

  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 -0.008 0.027" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="3.965e-06" ixy="0" ixz="0" iyy="4.250e-06" iyz="0" izz="9.250e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.008 0.027" rpy="0 0 0"/>
      <geometry><box size="0.022 0.016 0.054"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 -0.008 0.027" rpy="0 0 0"/>
      <geometry><box size="0.022 0.016 0.054"/></geometry>
    </collision>
  </link>

  <!-- tool centre point: empty, massless. -->
  <link name="panda_tcp"/>

  <!-- ================= joints ================= -->
  <!-- Efforts: 87 N m (joints 1-4), 12 N m (joints 5-7), 20 N (fingers). -->

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 -1" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>

  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>

  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>

  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>

  <joint name="panda_hand_tcp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>

</robot>
