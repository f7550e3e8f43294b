<?xml version="1.0"?>
<!-- ROBOTIS TurtleBot3 Burger: two driven wheels and a ball caster, written for slipmpc from the published numbers.
     Sources and what differs from them: the comments of turtlebot3-burger.toml next to this file. -->
<robot name="turtlebot3-burger">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.032 0.0 0.07"/>
      <mass value="0.82573504"/>
      <inertia ixx="0.0022124416" ixy="-1.2294101e-05" ixz="3.4938785e-05" iyy="0.0021193702" iyz="-5.0120904e-06" izz="0.0020064271"/>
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
    <origin xyz="0.0 0.08 0.023" rpy="0 0 0"/>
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
    <origin xyz="0.0 -0.08 0.023" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="caster_back_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision><geometry><box size="0.030 0.009 0.020"/></geometry></collision>
  </link>
  <joint name="caster_back_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_back_link"/>
    <origin xyz="-0.081 0.0 -0.004"/>
  </joint>
</robot>
