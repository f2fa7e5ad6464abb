<!-- A closing tag without its ">": the error names the tag and where it starts. -->
<robot name="r">
  <link name="a"/>
  <joint name="j" type="fixed">
    <parent link="a"/>
    <child link="b"/>
  </joint
  <link name="b"/>
</robot>
