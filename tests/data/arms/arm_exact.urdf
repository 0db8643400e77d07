<?xml version="1.0"?>
<!-- A PUMA-like arm (b = 0.15, c2 = c3 = 0.432 m, singular wrist at q = 0), joint frames turned by rpy = +-pi/2 written in full; transmission-less, <limit effort> in N m. -->
<robot name="arm_exact">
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
</robot>
