<?xml version="1.0"?>
<!-- A base and three arm links whose middle joint is fixed: link1 and link2 become one
     body (mass 3 + 1 kg, common CoM, inertias moved there by the parallel-axis theorem).
     link2 is rolled by pi/2 about x (its z axis points along -y of the base) and its
     inertial frame is yawed by pi/2, so the lumped inertia needs both rotations.
     joint2 is continuous (velocity and effort limits only). The end effector is the
     origin of the massless link "tool". Numbers chosen for a hand check (models/README.md,
     tools/tests/test_urdf.py). -->
<robot name="merge3">
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="50"/>
      <inertia ixx="5" ixy="0" ixz="0" iyy="6" iyz="0" izz="7"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="1.5" effort="30"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.25"/>
      <mass value="3"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="elbow_mount" type="fixed">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.5" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 1.5707963267948966"/>
      <mass value="1"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.015"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.4"/>
    <axis xyz="1 0 0"/>
    <limit velocity="2" effort="10"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0 0 0.3"/>
  </joint>
  <link name="tool"/>
</robot>
