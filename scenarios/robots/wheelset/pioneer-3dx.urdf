<?xml version="1.0"?>
<!-- Adept MobileRobots Pioneer 3-DX: two driven wheels and a swivel caster, written for slipmpc from the published numbers.
     Sources and what differs from them: the comments of pioneer-3dx.toml next to this file. -->
<robot name="pioneer-3dx">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.045 0.0 0.1"/>
      <mass value="8.0"/>
      <inertia ixx="0.1" ixy="0.0" ixz="0.0" iyy="0.1" iyz="0.0" izz="0.235"/>
    </inertial>
  </link>
  <link name="left_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0012" ixy="0.0" ixz="0.0" iyy="0.0024" iyz="0.0" izz="0.0012"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0975" length="0.047"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel_link"/>
    <origin xyz="0.0 0.165 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="right_wheel_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0012" ixy="0.0" ixz="0.0" iyy="0.0024" iyz="0.0" izz="0.0012"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0975" length="0.047"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel_link"/>
    <origin xyz="0.0 -0.165 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="caster_swivel"/>
  <joint name="base_caster_swivel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_swivel"/>
    <origin xyz="-0.185 0 0.036"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="caster_wheel">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <collision>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0375" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="caster_wheel_joint" type="continuous">
    <parent link="caster_swivel"/>
    <child link="caster_wheel"/>
    <origin xyz="-0.026 0 -0.016"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
