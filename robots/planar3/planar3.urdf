<?xml version="1.0" encoding="utf-8"?>
<!--
  planar3: a hand-written, fixed-base, planar 3-link arm for Strata's tests.
  All three joints rotate about +y; at q = 0 every link extends along +x, so the
  arm moves in the world x-z plane and gravity (-z) acts in that plane.
  Link i is a thin rod of length l_i and mass m_i with its centre of mass at
  l_i / 2; rotational inertia m_i l_i^2 / 12 about y and z, 1e-3 about the rod
  axis x. See README.md next to this file for the closed-form parameters.
  Licence: Apache-2.0, as the rest of the Strata repository (written for Strata; no upstream).
-->
<robot name="planar3">
  <!-- Root link, fixed to the world. No inertial element. -->
  <link name="base"/>

  <!-- l1 = 1.0 m, m1 = 1.0 kg, m1 l1^2 / 12 = 1/12 -->
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.083333333333333333" iyz="0" izz="0.083333333333333333"/>
    </inertial>
  </link>

  <!-- l2 = 0.8 m, m2 = 0.8 kg, m2 l2^2 / 12 = 0.512 / 12 -->
  <link name="link2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.042666666666666667" iyz="0" izz="0.042666666666666667"/>
    </inertial>
  </link>

  <!-- l3 = 0.6 m, m3 = 0.6 kg, m3 l3^2 / 12 = 0.216 / 12 -->
  <link name="link3">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.018"/>
    </inertial>
  </link>

  <!-- End-effector frame at the tip of link3: massless, no inertial element. -->
  <link name="tool"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="100.0" velocity="10.0"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="100.0" velocity="10.0"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="100.0" velocity="10.0"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
</robot>
