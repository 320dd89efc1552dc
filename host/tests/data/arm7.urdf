<?xml version="1.0"?>
<!-- A representative seven-axis arm with a telescopic (prismatic) fourth joint for robcal's
     URDF tests: rpy origins, axes along y and z of their frames, one joint without an
     <origin> element, one continuous joint. Not a real product's data. -->
<robot name="arm7">
  <link name="base"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="l4"/>
  <link name="l5"/>
  <link name="l6"/>
  <link name="l7"/>
  <link name="flange"/>

  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.34" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="l1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="1.5"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="80" velocity="1.5"/>
  </joint>
  <joint name="j3" type="revolute">
    <origin xyz="0 0 0.4" rpy="0 0 0.2"/>
    <parent link="l2"/>
    <child link="l3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="60" velocity="1.5"/>
  </joint>
  <joint name="j4" type="prismatic">
    <origin xyz="0.03 0 0.05" rpy="0.1 -0.15 0"/>
    <parent link="l3"/>
    <child link="l4"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.3" effort="200" velocity="0.2"/>
  </joint>
  <joint name="j5" type="revolute">
    <origin xyz="0 0.02 0.2" rpy="0 1.5707963267948966 0"/>
    <parent link="l4"/>
    <child link="l5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="40" velocity="2"/>
  </joint>
  <joint name="j6" type="revolute">
    <origin xyz="-0.25 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="l5"/>
    <child link="l6"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="40" velocity="2"/>
  </joint>
  <joint name="j7" type="continuous">
    <origin xyz="0 0 0.09" rpy="0.2 0.1 -0.3"/>
    <parent link="l6"/>
    <child link="l7"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j_flange" type="fixed">
    <origin xyz="0 0 0.06"/>
    <parent link="l7"/>
    <child link="flange"/>
  </joint>
</robot>
