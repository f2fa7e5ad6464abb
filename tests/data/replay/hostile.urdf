<?xml version="1.0"?>
<!-- A hostile URDF for the replay's safety tests (tests/replay.rs, tests/replay_e2e.rs): a link
     named with a script, and a mesh path that points at a local file which is not a mesh
     (not_a_mesh.stl, holding a marker string). The replay must show the name as text, run no
     script from it, and embed none of the file's bytes. -->
<robot name="&lt;img src=x onerror=alert(2)&gt;">
  <link name="base">
    <visual>
      <geometry><mesh filename="not_a_mesh.stl"/></geometry>
    </visual>
  </link>
  <joint name="j&lt;b&gt;1" type="revolute">
    <parent link="base"/>
    <child link="&lt;/script&gt;&lt;script&gt;document.title='pwned'&lt;/script&gt;"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="2"/>
  </joint>
  <link name="&lt;/script&gt;&lt;script&gt;document.title='pwned'&lt;/script&gt;">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.17" iyz="0" izz="0.17"/>
    </inertial>
    <flexibility flexural_rigidity="2000" modes="1" length="1.0" axis="1 0 0"/>
  </link>
</robot>
