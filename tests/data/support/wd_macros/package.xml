<?xml version="1.0"?>
<package format="2">
  <name>wd_macros</name>
  <version>0.1.0</version>
  <description>Test fixture: the arm's xacro macro and materials, in a package of their own.</description>
  <maintainer email="dev@wristdrake.invalid">wristdrake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
