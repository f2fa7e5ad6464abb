<!-- An element left open: the error names it and where it opened. -->
<robot name="r">
  <link name="a">
    <inertial>
      <mass value="1"/>
  </link>
</robot>
