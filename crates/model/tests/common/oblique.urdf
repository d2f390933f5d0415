<?xml version="1.0"?>
<robot name="oblique">
  <!-- The base carries mass: a massless free-flyer root with one moving
       child joint would make A singular (the base could follow j1). -->
  <link name="base">
    <inertial><origin xyz="0 0 -0.05"/><mass value="2.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.05"/></inertial>
  </link>
  <link name="l1">
    <inertial><origin xyz="0.05 0.02 0.1" rpy="0.3 -0.2 0.5"/><mass value="1.2"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0.1 0 -0.05" rpy="0 0.7 0"/><mass value="0.9"/>
      <inertia ixx="0.012" ixy="-0.001" ixz="0.0005" iyy="0.018" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="l2_cover">
    <inertial><origin xyz="0.02 0.03 0.01" rpy="0.2 0.1 -0.4"/><mass value="0.3"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.003" iyz="-0.0002" izz="0.0025"/></inertial>
  </link>
  <link name="l3">
    <inertial><origin xyz="0 0.04 0.08" rpy="0 0 0"/><mass value="0.7"/>
      <inertia ixx="0.006" ixy="0" ixz="0.0003" iyy="0.005" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="l4">
    <inertial><origin xyz="0.06 -0.01 0" rpy="-0.5 0.3 0.9"/><mass value="0.5"/>
      <inertia ixx="0.003" ixy="0.0002" ixz="0.0001" iyy="0.004" iyz="0.0003" izz="0.0035"/></inertial>
  </link>
  <link name="l5">
    <inertial><origin xyz="0.03 0.03 0.03" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0.3" rpy="0 0.4 0"/><axis xyz="0 0 -1"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <joint name="cover" type="fixed">
    <parent link="l2"/><child link="l2_cover"/>
    <origin xyz="0.05 0.05 0" rpy="0.5 0 0.2"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.15 0 0" rpy="0 0 0.6"/><axis xyz="1 1 0"/>
    <limit lower="-0.2" upper="0.3" effort="100" velocity="1"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0 0.1 0.05" rpy="-0.3 0 1.0"/><axis xyz="0 -1 0"/>
    <limit effort="30" velocity="5"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l2"/><child link="l5"/>
    <origin xyz="0 -0.2 0.1" rpy="0.2 0.2 0.2"/><axis xyz="-1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="3"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="l5"/><child link="tip"/>
    <origin xyz="0.1 0 0" rpy="0 0 0.3"/>
  </joint>
</robot>
