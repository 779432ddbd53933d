<?xml version="1.0"?>
<!-- Two 0.5 m links in the x-z plane, joints about y, gravity along -z. -->
<robot name="two_link">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0209" iyz="0" izz="0.0209"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.25 0 0"/><mass value="0.6"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0126" iyz="0" izz="0.0126"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="fore"/><child link="tool"/><origin xyz="0.5 0 0"/>
  </joint>
</robot>
