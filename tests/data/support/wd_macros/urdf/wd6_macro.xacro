<?xml version="1.0"?>
<robot xmlns:xacro="http://ros.org/wiki/xacro">
  <!-- a package:// include, resolved through the same package map as $(find) -->
  <xacro:include filename="package://wd_macros/urdf/materials.xacro"/>
  <xacro:macro name="wd6" params="prefix tool_length">
    <link name="${prefix}base_link">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/base_link.dae"/></geometry>
        <xacro:material_wd_grey/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/base_link.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_1">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_1.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_1.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_2">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_2.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_2.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_3">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_3.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_3.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_4">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_4.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_4.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_5">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_5.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_5.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}link_6">
      <visual>
        <geometry><mesh filename="package://wd6_support/meshes/visual/link_6.stl"/></geometry>
        <xacro:material_wd_orange/>
      </visual>
      <collision>
        <geometry><mesh filename="package://wd6_support/meshes/collision/link_6.stl"/></geometry>
      </collision>
    </link>
    <link name="${prefix}tool0"/>
    <joint name="${prefix}joint_1" type="revolute">
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <parent link="${prefix}base_link"/>
      <child link="${prefix}link_1"/>
      <axis xyz="0 0 1"/>
      <limit lower="${radians(-170)}" upper="${radians(170)}" effort="0" velocity="3.0"/>
    </joint>
    <joint name="${prefix}joint_2" type="revolute">
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <parent link="${prefix}link_1"/>
      <child link="${prefix}link_2"/>
      <axis xyz="0 1 0"/>
      <limit lower="${radians(-110)}" upper="${radians(110)}" effort="0" velocity="3.0"/>
    </joint>
    <joint name="${prefix}joint_3" type="revolute">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <parent link="${prefix}link_2"/>
      <child link="${prefix}link_3"/>
      <axis xyz="0 1 0"/>
      <limit lower="${radians(-130)}" upper="${radians(130)}" effort="0" velocity="3.0"/>
    </joint>
    <joint name="${prefix}joint_4" type="revolute">
      <origin xyz="0.1 0 0.03" rpy="0 0 0"/>
      <parent link="${prefix}link_3"/>
      <child link="${prefix}link_4"/>
      <axis xyz="1 0 0"/>
      <limit lower="${radians(-185)}" upper="${radians(185)}" effort="0" velocity="6.0"/>
    </joint>
    <joint name="${prefix}joint_5" type="revolute">
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <parent link="${prefix}link_4"/>
      <child link="${prefix}link_5"/>
      <axis xyz="0 1 0"/>
      <limit lower="${radians(-120)}" upper="${radians(120)}" effort="0" velocity="6.0"/>
    </joint>
    <joint name="${prefix}joint_6" type="revolute">
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <parent link="${prefix}link_5"/>
      <child link="${prefix}link_6"/>
      <axis xyz="1 0 0"/>
      <limit lower="${radians(-350)}" upper="${radians(350)}" effort="0" velocity="6.0"/>
    </joint>
    <joint name="${prefix}joint_6-tool0" type="fixed">
      <origin xyz="${tool_length} 0 0" rpy="0 ${pi/2} 0"/>
      <parent link="${prefix}link_6"/>
      <child link="${prefix}tool0"/>
    </joint>
  </xacro:macro>
</robot>
