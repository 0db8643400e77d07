<?xml version="1.0"?>
<robot xmlns:xacro="http://ros.org/wiki/xacro">
  <xacro:macro name="material_wd_orange">
    <material name="wd_orange"><color rgba="1.0 0.43 0.0 1.0"/></material>
  </xacro:macro>
  <xacro:macro name="material_wd_grey">
    <material name="wd_grey"><color rgba="0.5 0.5 0.5 1.0"/></material>
  </xacro:macro>
</robot>
