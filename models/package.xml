<?xml version="1.0"?>
<package format="2">
  <name>wristdrake</name>
  <version>0.1.0</version>
  <description>Model of the 6-joint arm of the 1985 NASA Langley wrist-singularity paper.</description>
  <maintainer email="dev@wristdrake.invalid">wristdrake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
