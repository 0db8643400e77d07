<?xml version="1.0"?>
<!-- A small 6R arm, published as ROS-Industrial support packages publish theirs: the
     top-level file includes the macro of another package through $(find ...). -->
<robot name="wd6" xmlns:xacro="http://ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="tool_length" default="0.1"/>
  <xacro:include filename="$(find wd_macros)/urdf/wd6_macro.xacro"/>
  <xacro:wd6 prefix="$(arg prefix)" tool_length="$(arg tool_length)"/>
</robot>
