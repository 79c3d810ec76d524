<?xml version="1.0"?>
<!-- Test model for the URDF->KDL conversion: a revolute joint about an oblique axis behind a
     rotated origin, a prismatic joint, a continuous joint, a fixed joint between moving ones, and
     inertials whose <origin> is rotated (inertia given in rotated axes), each physical (principal moments satisfy
     the triangle inequality). -->
<robot name="joint_types">
  <link name="base"/>
  <joint name="ja" type="revolute">
    <origin xyz="0.1 0 0.2" rpy="0.3 0.2 0.1"/>
    <parent link="base"/><child link="la"/>
    <axis xyz="1 1 0"/><limit lower="-1.5" upper="1.2" velocity="1.5" effort="40"/>
  </joint>
  <link name="la">
    <inertial><origin xyz="0.05 -0.02 0.1" rpy="0.4 -0.3 0.7"/><mass value="2.5"/>
      <inertia ixx="0.03" ixy="0.002" ixz="-0.001" iyy="0.02" iyz="0.003" izz="0.015"/></inertial>
  </link>
  <joint name="jb" type="prismatic">
    <origin xyz="0 0 0.3" rpy="0 0.5 0"/>
    <parent link="la"/><child link="lb"/>
    <axis xyz="0 1 0"/><limit lower="-0.2" upper="0.4" velocity="0.5" effort="200"/>
  </joint>
  <link name="lb">
    <inertial><origin xyz="0 0.1 0.02" rpy="1.0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="jfix" type="fixed">
    <origin xyz="0.05 0.05 0.1" rpy="0 0 0.6"/>
    <parent link="lb"/><child link="lfix"/>
  </joint>
  <link name="lfix">
    <inertial><origin xyz="0.01 0 0" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="jc" type="continuous">
    <origin xyz="0.2 0 0" rpy="-0.4 0 0"/>
    <parent link="lfix"/><child link="lc"/>
    <axis xyz="0 0.6 0.8"/><limit velocity="4" effort="5"/>
  </joint>
  <link name="lc">
    <inertial><origin xyz="0.03 0.01 0.04" rpy="0 0.9 0"/><mass value="0.7"/>
      <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial>
  </link>
  <joint name="jtool" type="fixed">
    <origin xyz="0 0 0.08" rpy="0.1 0.2 0.3"/>
    <parent link="lc"/><child link="tool"/>
  </joint>
  <link name="tool"/>
</robot>
