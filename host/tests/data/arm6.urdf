<?xml version="1.0"?>
<!-- A representative six-axis industrial arm (about 1.5 m reach) for robcal's URDF tests:
     origins with rpy, joint 4 on a tilted axis, a fixed flange -> tool0 joint and a gripper
     finger that mimics another (outside the chain). Not a real product's data. -->
<robot name="arm6">
  <link name="world"/>
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="tool0"/>
  <link name="finger_left"/>
  <link name="finger_right"/>

  <joint name="world_to_base" type="fixed">
    <origin xyz="0.5 -0.2 0.1" rpy="0 0 0.3"/>
    <parent link="world"/>
    <child link="base_link"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0.45" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0.15 0 0.2" rpy="1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.7" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0.6 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="1.2" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0.12 0.1 0" rpy="0 1.5707963267948966 0.05"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0.08 -0.06 1"/>
    <limit lower="-3.1" upper="3.1" effort="50" velocity="3"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0.62" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.1" upper="2.1" effort="50" velocity="3"/>
  </joint>
  <joint name="joint_6" type="continuous">
    <origin xyz="0.0 -0.05 0.0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 -1"/>
  </joint>
  <joint name="flange" type="fixed">
    <origin xyz="0.01 0 0.11" rpy="0 0 3.141592653589793"/>
    <parent link="link_6"/>
    <child link="tool0"/>
  </joint>
  <joint name="finger_left_joint" type="prismatic">
    <origin xyz="0 0.02 0.05" rpy="0 0 0"/>
    <parent link="tool0"/>
    <child link="finger_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <joint name="finger_right_joint" type="prismatic">
    <origin xyz="0 -0.02 0.05" rpy="0 0 0"/>
    <parent link="tool0"/>
    <child link="finger_right"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="finger_left_joint" multiplier="1" offset="0"/>
  </joint>
</robot>
