<?xml version="1.0"?>
<!-- 8-DoF test arm (the largest chain the configuration accepts): arm6.urdf with two more light
     wrist joints. Joints 1..8 along base z at heights 0.1, 0.3, 0.7, 1.0, 1.1, 1.2, 1.26, 1.32
     (q = 0), axes z y y z y z y z, tool flange 0.05 above joint 8. -->
<robot name="arm8">
  <link name="base_link"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="2" effort="100"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="3"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <parent link="link1"/><child link="link2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="2" effort="100"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.01 0 0.2" rpy="0 0 0"/><mass value="4"/>
      <inertia ixx="0.06" ixy="0.001" ixz="0" iyy="0.06" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j3" type="revolute">
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <parent link="link2"/><child link="link3"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" velocity="2" effort="60"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0.01 0.15" rpy="0 0 0"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0.001" iyy="0.02" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="j4" type="revolute">
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <parent link="link3"/><child link="link4"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="20"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="j5" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="link4"/><child link="link5"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="3" effort="20"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0.005 0 0.05" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0008"/></inertial>
  </link>
  <joint name="j6" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="link5"/><child link="link6"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="10"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="j7" type="revolute">
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <parent link="link6"/><child link="link7"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="3" effort="10"/>
  </joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/></inertial>
  </link>
  <joint name="j8" type="revolute">
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <parent link="link7"/><child link="link8"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="5"/>
  </joint>
  <link name="link8">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <parent link="link8"/><child link="tool"/>
  </joint>
  <link name="tool"/>
</robot>
