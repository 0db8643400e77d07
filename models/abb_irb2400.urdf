<?xml version="1.0"?>
<!--
  ABB IRB 2400 with primitive geometry, for wristdrake.

  Kinematics, joint names, link names, joint limits and velocity limits are the
  published numbers of the ROS-Industrial support package abb_irb2400_support
  (urdf/irb2400_macro.xacro, https://github.com/ros-industrial/abb, Apache-2.0;
  see NOTICE). The meshes are replaced by cylinders. OPW parameters (a1, a2, b,
  c1, c2, c3, c4) = (0.100, -0.135, 0, 0.615, 0.705, 0.755, 0.085), joint 3 zero
  offset -90 deg (the forearm is horizontal at q = 0).

  Mass properties are APPROXIMATIONS, not ABB data: the arm's nominal mass of
  about 380 kg shared among the links, each link a uniform solid cylinder.
  Effort limits (N m) are APPROXIMATIONS too (the support package publishes 0):
  joints 2 and 3 about twice this model's largest gravity torque over the joint
  ranges (1273 and 383 N m, computed with Drake at 3000 random poses), joint 1 half
  of joint 2, the wrist joints round numbers far above their gravity torques (4 N m).
  One transmission per joint makes Drake add the actuators (for plant: dynamic).
-->
<robot name="abb_irb2400">
  <material name="abb_orange"><color rgba="1 0.43 0 1"/></material>
  <material name="abb_grey"><color rgba="0.3 0.3 0.3 1"/></material>
  <link name="base_link">
    <!-- approximation: a uniform solid cylinder of 120 kg, radius 0.25 m, length 0.3 m -->
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="120"/>
      <inertia ixx="2.775" ixy="0" ixz="0" iyy="2.775" iyz="0" izz="3.75"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.25" length="0.3"/></geometry>
      <material name="abb_grey"/>
    </visual>
  </link>
  <link name="link_1">
    <!-- approximation: a uniform solid cylinder of 100 kg, radius 0.17 m, length 0.615 m -->
    <inertial>
      <origin xyz="0.05 0 0.31" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="3.87438" ixy="0" ixz="0" iyy="3.87438" iyz="0" izz="1.445"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0.31" rpy="0 0 0"/>
      <geometry><cylinder radius="0.17" length="0.615"/></geometry>
      <material name="abb_orange"/>
    </visual>
  </link>
  <link name="link_2">
    <!-- approximation: a uniform solid cylinder of 60 kg, radius 0.09 m, length 0.705 m -->
    <inertial>
      <origin xyz="0 0 0.3525" rpy="0 0 0"/>
      <mass value="60"/>
      <inertia ixx="2.60662" ixy="0" ixz="0" iyy="2.60662" iyz="0" izz="0.243"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3525" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.705"/></geometry>
      <material name="abb_orange"/>
    </visual>
  </link>
  <link name="link_3">
    <!-- approximation: a uniform solid cylinder of 50 kg, radius 0.1 m, length 0.3 m -->
    <inertial>
      <origin xyz="0.13 0 0.1" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="0.25" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.13 0 0.1" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.1" length="0.3"/></geometry>
      <material name="abb_orange"/>
    </visual>
  </link>
  <link name="link_4">
    <!-- approximation: a uniform solid cylinder of 30 kg, radius 0.07 m, length 0.497 m -->
    <inertial>
      <origin xyz="0.2485 0 0" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="0.0735" ixy="0" ixz="0" iyy="0.654273" iyz="0" izz="0.654273"/>
    </inertial>
    <visual>
      <origin xyz="0.2485 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.07" length="0.497"/></geometry>
      <material name="abb_orange"/>
    </visual>
  </link>
  <link name="link_5">
    <!-- approximation: a uniform solid cylinder of 15 kg, radius 0.06 m, length 0.12 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.0315" ixy="0" ixz="0" iyy="0.027" iyz="0" izz="0.0315"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="abb_grey"/>
    </visual>
  </link>
  <link name="link_6">
    <!-- approximation: a uniform solid cylinder of 5 kg, radius 0.04 m, length 0.04 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.00266667" iyz="0" izz="0.00266667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="abb_grey"/>
    </visual>
  </link>
  <link name="tool0"/>
  <link name="base"/>
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="1300" velocity="2.618"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0.1 0 0.615" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7453" upper="1.9199" effort="2600" velocity="2.618"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 0.705" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0472" upper="1.1345" effort="800" velocity="2.618"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0.258 0 0.135" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.49" upper="3.49" effort="100" velocity="6.2832"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0.497 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="100" velocity="6.2832"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0.085 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.9813" upper="6.9813" effort="50" velocity="7.854"/>
  </joint>
  <transmission name="joint_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_4_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_5_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_5_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_6_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_6_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <joint name="joint_6-tool0" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- ROS base_link to ABB World Coordinates transform -->
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
