<?xml version="1.0"?>
<!-- ROBOTIS TurtleBot3 Waffle: two driven wheels and two ball casters, written for slipmpc from the published numbers.
     Sources and what differs from them: the comments of turtlebot3-waffle.toml next to this file. -->
<robot name="turtlebot3-waffle">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.064 0.0 0.047"/>
      <mass value="1.3729096"/>
      <inertia ixx="0.0087002718" ixy="-4.7576583e-05" ixz="0.00011160499" iyy="0.0086195418" iyz="-3.5422299e-06" izz="0.014612727"/>
    </inertial>
  </link>
  <link name="wheel_left_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.02849894"/>
      <inertia ixx="1.1192413e-05" ixy="0.0" ixz="0.0" iyy="2.0712558e-05" iyz="0.0" izz="1.117558e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
    </collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0.0 0.144 0.023" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="wheel_right_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.02849894"/>
      <inertia ixx="1.1192413e-05" ixy="0.0" ixz="0.0" iyy="2.0712558e-05" iyz="0.0" izz="1.117558e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0.0 -0.144 0.023" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="caster_back_right_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision><geometry><box size="0.030 0.009 0.020"/></geometry></collision>
  </link>
  <joint name="caster_back_right_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_back_right_link"/>
    <origin xyz="-0.177 -0.064 -0.004"/>
  </joint>
  <link name="caster_back_left_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision><geometry><box size="0.030 0.009 0.020"/></geometry></collision>
  </link>
  <joint name="caster_back_left_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_back_left_link"/>
    <origin xyz="-0.177 0.064 -0.004"/>
  </joint>
</robot>
