<?xml version="1.0"?>
<!-- A small 6-joint arm for the sim_ode tests (not a real robot): round numbers so that the
  expected sensor readings can be worked out by hand. station = the common frame. The hand
  inertial is offset sideways so that the sensor torque c x m g is not trivial. -->
<robot name="test_arm">
  <link name="station">
    <collision><origin xyz="0 0 -0.05"/><geometry><box size="0.3 0.3 0.1"/></geometry></collision>
  </link>
  <joint name="mount" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="station"/><child link="base"/>
  </joint>
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="3.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.08" length="0.1"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1"/><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="2"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0.01 0.08"/><mass value="2.0"/><inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.006"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <origin xyz="0 0 0.2"/><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="2.0" effort="80" velocity="2"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.01 0 0.15"/><mass value="1.5"/><inertia ixx="0.013" ixy="0.001" ixz="0" iyy="0.013" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.08 0.08 0.3"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute">
    <origin xyz="0 0 0.3"/><parent link="l2"/><child link="l3"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="2"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0 0 0.12"/><mass value="1.0"/><inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0.125"/><geometry><box size="0.06 0.06 0.25"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute">
    <origin xyz="0 0 0.25"/><parent link="l3"/><child link="l4"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="20" velocity="2.5"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.6"/><inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0005"/></inertial>
  </link>
  <joint name="j5" type="revolute">
    <origin xyz="0 0 0.05"/><parent link="l4"/><child link="l5"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="20" velocity="2.5"/>
  </joint>
  <link name="l5">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.4"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/></inertial>
    <collision><origin xyz="0 0 0.04"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="j6" type="revolute">
    <origin xyz="0 0 0.08"/><parent link="l5"/><child link="l6"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="3"/>
  </joint>
  <link name="l6">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.3"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="l6_to_flange" type="fixed">
    <origin xyz="0 0 0.02"/><parent link="l6"/><child link="flange"/>
  </joint>
  <link name="flange"/>
  <joint name="flange_to_ft" type="fixed">
    <origin xyz="0 0 0.01" rpy="0 0 -0.785398163397448"/><parent link="flange"/><child link="ft"/>
  </joint>
  <!-- sensor: its mass is on the arm side -->
  <link name="ft">
    <inertial><origin xyz="0 0 0"/><mass value="0.2"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
  <joint name="ft_to_hand" type="fixed">
    <origin xyz="0 0 0.01" rpy="0 0 0.5"/><parent link="ft"/><child link="hand"/>
  </joint>
  <!-- tool side: 0.8 kg, CoM (0.02, -0.01, 0.06) in the hand frame -->
  <link name="hand">
    <inertial><origin xyz="0.02 -0.01 0.06"/><mass value="0.8"/><inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0006"/></inertial>
    <collision><origin xyz="0 0 0.06"/><geometry><box size="0.08 0.1 0.12"/></geometry></collision>
  </link>
  <joint name="hand_to_palm" type="fixed">
    <origin xyz="0 -0.02 0.07"/><parent link="hand"/><child link="palm"/>
  </joint>
  <link name="palm"/>
</robot>
