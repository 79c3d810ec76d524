<?xml version="1.0"?>
<!-- Invalid for an arm model: a floating joint in the chain (expect ModelError naming it). -->
<robot name="floating_joint">
  <link name="world_link"/>
  <joint name="free_base" type="floating">
    <parent link="world_link"/><child link="body"/>
  </joint>
  <link name="body"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="body"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>
  <link name="arm"/>
</robot>
