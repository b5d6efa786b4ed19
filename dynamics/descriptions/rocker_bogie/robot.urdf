<?xml version="1.0"?>
<robot name="example six-wheeled rocker-bogie rover">
  <!-- x forward, y left, z up; rocker, bogie and strut angles counter-clockwise in the side view (about -y) -->
  <link name="chassis">
    <inertial>
      <origin xyz="0.0 0.0 0.06" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.09125000000000001" ixy="0" ixz="0" iyy="0.19125" iyz="0" izz="0.26"/>
    </inertial>
  </link>
  <link name="left_rocker">
    <inertial>
      <origin xyz="0.02 0.0 -0.08" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.003466666666666667" ixy="0" ixz="0" iyy="0.02416666666666667" iyz="0" izz="0.020966666666666665"/>
    </inertial>
  </link>
  <joint name="rocker_left" type="revolute">
    <parent link="chassis"/>
    <child link="left_rocker"/>
    <origin xyz="0.0 0.25 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="0.6" effort="0" velocity="0"/>
  </joint>
  <link name="left_strut">
    <inertial>
      <origin xyz="0.0 0.0 -0.08" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0011333333333333334" ixy="0" ixz="0" iyy="0.0011333333333333334" iyz="0" izz="0.00013333333333333334"/>
    </inertial>
  </link>
  <joint name="front_left_knee" type="revolute">
    <parent link="left_rocker"/>
    <child link="left_strut"/>
    <origin xyz="0.3 0.0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="0.8" effort="0" velocity="0"/>
  </joint>
  <link name="left_bogie">
    <inertial>
      <origin xyz="0.0 0.0 -0.06" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0010666666666666667" ixy="0" ixz="0" iyy="0.00866666666666667" iyz="0" izz="0.007813333333333335"/>
    </inertial>
  </link>
  <joint name="bogie_left" type="revolute">
    <parent link="left_rocker"/>
    <child link="left_bogie"/>
    <origin xyz="-0.2 0.0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="0.8" effort="0" velocity="0"/>
  </joint>
  <link name="front_left_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="front_left_axle" type="continuous">
    <parent link="left_strut"/>
    <child link="front_left_wheel"/>
    <origin xyz="0.0 0.06 -0.17" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="middle_left_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="middle_left_axle" type="continuous">
    <parent link="left_bogie"/>
    <child link="middle_left_wheel"/>
    <origin xyz="0.15 0.06 -0.12" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="rear_left_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="rear_left_axle" type="continuous">
    <parent link="left_bogie"/>
    <child link="rear_left_wheel"/>
    <origin xyz="-0.15 0.06 -0.12" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="right_rocker">
    <inertial>
      <origin xyz="0.02 0.0 -0.08" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.003466666666666667" ixy="0" ixz="0" iyy="0.02416666666666667" iyz="0" izz="0.020966666666666665"/>
    </inertial>
  </link>
  <joint name="rocker_right" type="revolute">
    <parent link="chassis"/>
    <child link="right_rocker"/>
    <origin xyz="0.0 -0.25 0.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="0.6" effort="0" velocity="0"/>
    <mimic joint="rocker_left" multiplier="-1.0" offset="0.0"/>
  </joint>
  <link name="right_strut">
    <inertial>
      <origin xyz="0.0 0.0 -0.08" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0011333333333333334" ixy="0" ixz="0" iyy="0.0011333333333333334" iyz="0" izz="0.00013333333333333334"/>
    </inertial>
  </link>
  <joint name="front_right_knee" type="revolute">
    <parent link="right_rocker"/>
    <child link="right_strut"/>
    <origin xyz="0.3 0.0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="0.8" effort="0" velocity="0"/>
  </joint>
  <link name="right_bogie">
    <inertial>
      <origin xyz="0.0 0.0 -0.06" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0010666666666666667" ixy="0" ixz="0" iyy="0.00866666666666667" iyz="0" izz="0.007813333333333335"/>
    </inertial>
  </link>
  <joint name="bogie_right" type="revolute">
    <parent link="right_rocker"/>
    <child link="right_bogie"/>
    <origin xyz="-0.2 0.0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="0.8" effort="0" velocity="0"/>
  </joint>
  <link name="front_right_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="front_right_axle" type="continuous">
    <parent link="right_strut"/>
    <child link="front_right_wheel"/>
    <origin xyz="0.0 -0.06 -0.17" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="middle_right_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="middle_right_axle" type="continuous">
    <parent link="right_bogie"/>
    <child link="middle_right_wheel"/>
    <origin xyz="0.15 -0.06 -0.12" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="rear_right_wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0018200000000000004"/>
    </inertial>
  </link>
  <joint name="rear_right_axle" type="continuous">
    <parent link="right_bogie"/>
    <child link="rear_right_wheel"/>
    <origin xyz="-0.15 -0.06 -0.12" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
</robot>
