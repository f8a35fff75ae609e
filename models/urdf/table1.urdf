<?xml version="1.0"?>
<!-- The table1 system (models/table1.json) with deliberately rotated link frames:
     every joint origin and inertial origin has a non-trivial rpy, axes and inertias
     are expressed in those frames, and the end effector is the fixed link "tool".
     Converted with the end effector at link "tool" and the name "table1"
     (see models/README.md). -->
<robot name="table1_urdf">
  <link name="base">
    <inertial>
      <origin xyz="0.12 -0.05 0.3" rpy="0.4 -0.3 0.9"/>
      <mass value="100.0"/>
      <inertia ixx="10.0" ixy="0.0" ixz="0.0"
               iyy="10.0" iyz="0.0" izz="10.0"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.12 -0.05 0.8" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0.19866933079506122 0.28962947762551555 0.9362933635841992"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.09933466539753061 0.14481473881275778 0.4681466817920996" rpy="0.6 0.1 -0.8"/>
      <mass value="10.0"/>
      <inertia ixx="0.976240194677873" ixy="0.11790493221398085" ixz="0.08317285254568109"
               iyy="0.4149121656549475" iyz="-0.41273442305140995" izz="0.7088476396671797"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.19866933079506122 0.28962947762551555 0.9362933635841992" rpy="-1.1 0.4 0.25"/>
    <axis xyz="0.7403839386216582 0.36337386828819385 0.5655007120034026"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="-0.060656390232942864 -0.3776200374120842 0.3220619655730941" rpy="-0.25 0.5 1.7"/>
      <mass value="10.0"/>
      <inertia ixx="0.18372053108819913" ixy="0.13540271964788972" ixz="0.22361899330254592"
               iyy="0.977539681951714" iyz="-0.037093447785049784" izz="0.9387397869600871"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="-0.12131278046588576 -0.7552400748241686 0.6441239311461884" rpy="0.7 1.2 -0.6"/>
    <axis xyz="0.7894180119382723 0.33351646245610445 0.515350338797"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="-0.18999588573436807 0.4624217790788224 -0.008225669431103071" rpy="1.0 -0.9 0.2"/>
      <mass value="10.0"/>
      <inertia ixx="0.9847498101510174" ixy="0.07571523850538385" ixz="-0.08808975667878245"
               iyy="0.624083542651133" iyz="0.4373543544613803" izz="0.4911666471978498"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.37999177146873614 0.9248435581576449 -0.016451338862206143" rpy="2.0 -0.35 1.4"/>
    <axis xyz="0.04757055861873619 0.6288250232930506 -0.7760902860062068"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.023785279309368097 0.3144125116465253 -0.3880451430031034" rpy="0.0 0.0 1.5707963267948966"/>
      <mass value="10.0"/>
      <inertia ixx="0.6441211810724452" ixy="0.026922201868341288" ixz="0.43922249295782706"
               iyy="0.9979633377574312" iyz="-0.03322714359950094" izz="0.45791548117012393"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.04757055861873619 0.6288250232930506 -0.7760902860062068" rpy="-0.45 0.8 -2.2"/>
    <axis xyz="-0.9597737637164898 0.2342659114132351 -0.15477016906112712"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.10646320692306473 0.4832986379169528 0.07133030323274146" rpy="-0.7 0.3 -0.4"/>
      <mass value="10.0"/>
      <inertia ixx="0.9586297269674685" ixy="0.1333112985859613" ixz="0.133228540139929"
               iyy="0.570418539014706" iyz="-0.4293147807073845" izz="0.5709517340178254"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.21292641384612945 0.9665972758339056 0.14266060646548293" rpy="1.3 0.15 0.9"/>
    <axis xyz="0.8582115659708832 0.38011148361705904 -0.3449466162411841"/>
    <limit lower="-3.1" upper="3.1" velocity="1.0" effort="20.0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.4291057829854418 0.1900557418085296 -0.17247330812059214" rpy="2.4 -0.6 0.35"/>
      <mass value="10.0"/>
      <inertia ixx="0.6991457008916803" ixy="0.31001968263453" ixz="-0.2900747425832085"
               iyy="0.6805357147773035" iyz="0.29891173203265836" izz="0.720318584331016"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link6"/>
    <child link="tool"/>
    <origin xyz="0.8582115659708834 0.38011148361705915 -0.34494661624118417" rpy="0.5 -1.0 0.2"/>
  </joint>
  <link name="tool"/>
</robot>
