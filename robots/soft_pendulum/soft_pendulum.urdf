<?xml version="1.0"?>
<!-- A planar double pendulum of two soft uniform links on rigid revolute joints (no joint
     springs, no rotors): the swinging soft-link test of issue 11. Both joints turn about +y (a
     positive angle turns the link downward); at q = 0 both links are horizontal along +x, the
     pose from which it is released under gravity. Each link: L = 1 m, m = 1 kg, a round rod of
     radius 10 mm (cross-section terms m r^2/2 axial, m r^2/4 transverse, on top of the thin-rod
     m L^2/12). Flexibility in soft_pendulum_flex.yaml; see README.md beside this file. -->
<robot name="soft_pendulum">
  <link name="base"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="50.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5.0e-5" ixy="0" ixz="0" iyy="0.083358333333" iyz="0" izz="0.083358333333"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="50.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="5.0e-5" ixy="0" ixz="0" iyy="0.083358333333" iyz="0" izz="0.083358333333"/>
    </inertial>
  </link>
</robot>
