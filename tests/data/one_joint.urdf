<?xml version="1.0"?>
<!-- One revolute joint about z; the moving link: 2 kg, centre of mass 0.5 m along x, izz 0.1 kg m^2
     about it (tests/rt/test_tracker_clutch.cpp: M = 0.1 + 2 * 0.5^2 = 0.6 kg m^2). -->
<robot name="one_joint">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="2" effort="50"/>
  </joint>
  <link name="arm">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
</robot>
