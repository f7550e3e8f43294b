<?xml version="1.0"?>
<!-- Dagu Wild Thumper 6WD: a six-wheel skid-steer (rover class), written for slipmpc from the published numbers.
     Sources and what differs from them: the comments of wildthumper-6wd.toml next to this file. -->
<robot name="wildthumper-6wd">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.01953846153846154"/>
      <mass value="1.9500000000000004"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.026503399999999996"/>
    </inertial>
  </link>
  <link name="front_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel_link"/>
    <origin xyz="0.15 0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="front_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel_link"/>
    <origin xyz="0.15 -0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="mid_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="mid_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="mid_left_wheel_link"/>
    <origin xyz="0.0 0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="mid_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="mid_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="mid_right_wheel_link"/>
    <origin xyz="0.0 -0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel_link"/>
    <origin xyz="-0.15 0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.0002022409166666667" ixy="0.0" ixz="0.0" iyy="0.0002973904999999999" iyz="0.0" izz="0.0002022409166666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.062" length="0.062"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel_link"/>
    <origin xyz="-0.15 -0.12 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
