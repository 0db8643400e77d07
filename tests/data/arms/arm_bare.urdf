<?xml version="1.0"?>
<!-- arm_exact as support packages publish arms: <limit effort> 0 on every joint, no <inertial>, collision boxes, cylinders and OBJ meshes. -->
<robot name="arm_bare">
  <link name="base_link"><collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.12" length="0.5"/></geometry></collision></link>
  <link name="link1"><collision><origin xyz="0 0 0"/><geometry><box size="0.2 0.3 0.2"/></geometry></collision></link>
  <link name="link2"><collision><origin xyz="0.216 0 0"/><geometry><mesh filename="box.obj" scale="0.45 0.12 0.12"/></geometry></collision></link>
  <link name="link3"><collision><origin xyz="0 0.216 0"/><geometry><box size="0.1 0.45 0.1"/></geometry></collision></link>
  <link name="link4"><collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision></link>
  <link name="link5"><collision><origin xyz="0 0 0"/><geometry><box size="0.06 0.06 0.06"/></geometry></collision></link>
  <link name="link6"><collision><origin xyz="0 0 0"/><geometry><mesh filename="box.obj" scale="0.05 0.05 0.02"/></geometry></collision></link>
  <link name="tool0"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.66" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.7" upper="2.7" effort="0" velocity="1.0"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0.15 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.9" upper="1.9" effort="0" velocity="1.0"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.432 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.3" upper="2.3" effort="0" velocity="1.0"/></joint>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0 0.432 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-4.6" upper="4.6" effort="0" velocity="1.0"/></joint>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-1.7" upper="1.7" effort="0" velocity="1.0"/></joint>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-4.6" upper="4.6" effort="0" velocity="1.0"/></joint>
  <joint name="joint6_to_tool0" type="fixed"><parent link="link6"/><child link="tool0"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
</robot>
