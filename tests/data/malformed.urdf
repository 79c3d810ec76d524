<?xml version="1.0"?>
<!-- Invalid on purpose: unterminated element (expect ModelError naming the file). -->
<robot name="malformed">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"
    <parent link="base"/><child link="l1"/>
