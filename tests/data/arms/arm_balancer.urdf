<?xml version="1.0"?>
<!-- arm_exact on a pedestal with a balancer (cylinder and piston, mimic joints of joint2, as on the ABB IRB 6640) and a two-finger gripper (one finger a mimic of the other). -->
<robot name="arm_balancer">
  <link name="pedestal"><inertial><mass value="50"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="pedestal_to_base" type="fixed"><parent link="pedestal"/><child link="base_link"/><origin xyz="0 0 0.5" rpy="0 0 0"/></joint>
  <link name="base_link"><inertial><origin xyz="0 0 0"/><mass value="20.0"/><inertia ixx="0.3" iyy="0.3" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 0"/><mass value="12.0"/><inertia ixx="0.2" iyy="0.2" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0 0"/><mass value="10.0"/><inertia ixx="0.15" iyy="0.15" izz="0.15" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0 0 0"/><mass value="6.0"/><inertia ixx="0.08" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link4"><inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link5"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link6"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool0"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.66" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.7" upper="2.7" effort="97.6" velocity="1.0"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0.15 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.9" upper="1.9" effort="186.4" velocity="1.0"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.432 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.3" upper="2.3" effort="89.4" velocity="1.0"/></joint>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0 0.432 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-4.6" upper="4.6" effort="24.2" velocity="1.0"/></joint>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.7" upper="1.7" effort="20.1" velocity="1.0"/></joint>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-4.6" upper="4.6" effort="21.3" velocity="1.0"/></joint>
  <joint name="joint6_to_tool0" type="fixed"><parent link="link6"/><child link="tool0"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <link name="link_cylinder"><inertial><mass value="3"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link_piston"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="joint_cylinder" type="revolute"><parent link="link1"/><child link="link_cylinder"/><origin xyz="-0.1 0.15 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="0" velocity="1"/><mimic joint="joint2" multiplier="-0.5" offset="0"/></joint>
  <joint name="joint_piston" type="prismatic"><parent link="link_cylinder"/><child link="link_piston"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-0.1" upper="0.1" effort="0" velocity="1"/><mimic joint="joint2" multiplier="0.05" offset="0"/></joint>
  <link name="finger_left"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger_right"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_left_joint" type="prismatic"><parent link="tool0"/><child link="finger_left"/><origin xyz="0 0.02 0.03"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <joint name="finger_right_joint" type="prismatic"><parent link="tool0"/><child link="finger_right"/><origin xyz="0 -0.02 0.03"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/><mimic joint="finger_left_joint"/></joint>

</robot>
