<?xml version="1.0"?>
<!--
  KUKA KR6 R900 sixx with primitive geometry, for wristdrake.

  Kinematics, joint names, link names, joint limits and velocity limits are the
  published numbers of the ROS-Industrial support package kuka_kr6_support
  (urdf/kr6r900sixx_macro.xacro, https://github.com/ros-industrial/kuka_experimental,
  BSD; see NOTICE). The meshes are replaced by cylinders. OPW parameters
  (a1, a2, b, c1, c2, c3, c4) = (0.025, -0.035, 0, 0.400, 0.455, 0.420, 0.080),
  joint 2 zero offset -90 deg, joint signs -1, 1, 1, -1, 1, -1 (URDF axes -Z, Y, Y,
  -X, Y, -X). tool0 is KUKA's $FLANGE frame (Z out of the flange).

  Mass properties are APPROXIMATIONS, not KUKA data: the arm's nominal mass of
  about 52 kg shared among the links, each link a uniform solid cylinder.
  Effort limits (N m) are APPROXIMATIONS too (the support package publishes 0):
  joints 2 and 3 about twice this model's largest gravity torque over the joint
  ranges (119 and 26 N m, computed with Drake at 3000 random poses), joint 1 half
  of joint 2, the wrist joints round numbers far above their gravity torques (1 N m).
  One transmission per joint makes Drake add the actuators (for plant: dynamic).
-->
<robot name="kuka_kr6r900sixx">
  <material name="kuka_orange"><color rgba="0.96 0.47 0.13 1"/></material>
  <material name="kuka_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <!-- approximation: a uniform solid cylinder of 12 kg, radius 0.12 m, length 0.2 m -->
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.0832" ixy="0" ixz="0" iyy="0.0832" iyz="0" izz="0.0864"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.2"/></geometry>
      <material name="kuka_black"/>
    </visual>
  </link>
  <link name="link_1">
    <!-- approximation: a uniform solid cylinder of 14 kg, radius 0.09 m, length 0.2 m -->
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="14"/>
      <inertia ixx="0.0750167" ixy="0" ixz="0" iyy="0.0750167" iyz="0" izz="0.0567"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.2"/></geometry>
      <material name="kuka_orange"/>
    </visual>
  </link>
  <link name="link_2">
    <!-- approximation: a uniform solid cylinder of 10 kg, radius 0.06 m, length 0.455 m -->
    <inertial>
      <origin xyz="0.2275 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.018" ixy="0" ixz="0" iyy="0.181521" iyz="0" izz="0.181521"/>
    </inertial>
    <visual>
      <origin xyz="0.2275 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.06" length="0.455"/></geometry>
      <material name="kuka_orange"/>
    </visual>
  </link>
  <link name="link_3">
    <!-- approximation: a uniform solid cylinder of 8 kg, radius 0.06 m, length 0.12 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.0168" ixy="0" ixz="0" iyy="0.0144" iyz="0" izz="0.0168"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="kuka_orange"/>
    </visual>
  </link>
  <link name="link_4">
    <!-- approximation: a uniform solid cylinder of 4 kg, radius 0.045 m, length 0.42 m -->
    <inertial>
      <origin xyz="0.21 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.00405" ixy="0" ixz="0" iyy="0.060825" iyz="0" izz="0.060825"/>
    </inertial>
    <visual>
      <origin xyz="0.21 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.045" length="0.42"/></geometry>
      <material name="kuka_orange"/>
    </visual>
  </link>
  <link name="link_5">
    <!-- approximation: a uniform solid cylinder of 3 kg, radius 0.04 m, length 0.09 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.003225" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.003225"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
      <material name="kuka_black"/>
    </visual>
  </link>
  <link name="link_6">
    <!-- approximation: a uniform solid cylinder of 1 kg, radius 0.03 m, length 0.02 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.000258333" iyz="0" izz="0.000258333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="kuka_black"/>
    </visual>
  </link>
  <link name="tool0"/>
  <link name="base"/>
  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.400" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" effort="120" velocity="6.2831853072"/>
  </joint>
  <joint name="joint_a2" type="revolute">
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.3161255788" upper="0.7853981634" effort="240" velocity="5.2359877560"/>
  </joint>
  <joint name="joint_a3" type="revolute">
    <origin xyz="0.455 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951024" upper="2.7227136331" effort="60" velocity="6.2831853072"/>
  </joint>
  <joint name="joint_a4" type="revolute">
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3.2288591162" upper="3.2288591162" effort="20" velocity="6.6497044501"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0.420 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" effort="20" velocity="6.7718774977"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0.080 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.1086523820" upper="6.1086523820" effort="10" velocity="10.7337748998"/>
  </joint>
  <transmission name="joint_a1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_a2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_a3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_a4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a4_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_a5_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a5_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint_a6_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_a6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_a6_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <joint name="joint_a6-tool0" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267949 0"/>
  </joint>
  <!-- ROS base_link to KUKA $ROBROOT coordinate system transform -->
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
