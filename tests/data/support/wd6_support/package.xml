<?xml version="1.0"?>
<package format="2">
  <name>wd6_support</name>
  <version>0.1.0</version>
  <description>Test fixture: a small 6R arm published as a support package (xacro, meshes).</description>
  <maintainer email="dev@wristdrake.invalid">wristdrake developers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>wd_macros</exec_depend>
</package>
