<?xml version="1.0"?>
<robot name="thesis four-wheeled wheel-legged platform, with its suspension differential">
  <link name="body">
    <inertial>
      <origin xyz="0.010260728606222794 0.0 0.0004901820850000988" rpy="0 0 0" />
      <mass value="3.118781521" />
      <inertia ixx="0.01981369378711489" ixy="0.0" ixz="0.0001377335329512371" iyy="0.03998696447458738" iyz="0.0" izz="0.053942474442653814" />
    </inertial>
  </link>
  <link name="rear_left_upper_link">
    <inertial>
      <origin xyz="0.05313794913 0.0 0.0" rpy="0 0 0" />
      <mass value="0.2405472118" />
      <inertia ixx="2.9924960510000004e-05" ixy="0" ixz="0" iyy="0.0002992496051" iyz="0" izz="0.0002992496051" />
    </inertial>
  </link>
  <link name="rear_left_lower_link">
    <inertial>
      <origin xyz="0.04101281719 0.0 0.0" rpy="0 0 0" />
      <mass value="0.5028172121" />
      <inertia ixx="6.600722172e-05" ixy="0" ixz="0" iyy="0.0006600722172" iyz="0" izz="0.0006600722172" />
    </inertial>
  </link>
  <link name="rear_left_wheel_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.02619019578" />
      <inertia ixx="1.4620053437999999e-05" ixy="0" ixz="0" iyy="2.436675573e-05" iyz="0" izz="1.4620053437999999e-05" />
    </inertial>
  </link>
  <joint name="rear_left_shoulder" type="revolute">
    <parent link="left_rocker" />
    <child link="rear_left_upper_link" />
    <origin xyz="-0.15 0.0 0.0" rpy="0.0 3.141592653589793 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="0.2792526803190927" upper="1.2566370614359172" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="rear_left_elbow" type="revolute">
    <parent link="rear_left_upper_link" />
    <child link="rear_left_lower_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.13439035240356337" upper="1.4835298641951802" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="rear_left_wheel" type="continuous">
    <parent link="rear_left_lower_link" />
    <child link="rear_left_wheel_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
  </joint>
  <link name="rear_right_upper_link">
    <inertial>
      <origin xyz="0.05313794913 0.0 0.0" rpy="0 0 0" />
      <mass value="0.2405472118" />
      <inertia ixx="2.9924960510000004e-05" ixy="0" ixz="0" iyy="0.0002992496051" iyz="0" izz="0.0002992496051" />
    </inertial>
  </link>
  <link name="rear_right_lower_link">
    <inertial>
      <origin xyz="0.04101281719 0.0 0.0" rpy="0 0 0" />
      <mass value="0.5028172121" />
      <inertia ixx="6.600722172e-05" ixy="0" ixz="0" iyy="0.0006600722172" iyz="0" izz="0.0006600722172" />
    </inertial>
  </link>
  <link name="rear_right_wheel_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.02619019578" />
      <inertia ixx="1.4620053437999999e-05" ixy="0" ixz="0" iyy="2.436675573e-05" iyz="0" izz="1.4620053437999999e-05" />
    </inertial>
  </link>
  <joint name="rear_right_shoulder" type="revolute">
    <parent link="right_rocker" />
    <child link="rear_right_upper_link" />
    <origin xyz="-0.15 0.0 0.0" rpy="0.0 3.141592653589793 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="0.2792526803190927" upper="1.2566370614359172" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="rear_right_elbow" type="revolute">
    <parent link="rear_right_upper_link" />
    <child link="rear_right_lower_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.13439035240356337" upper="1.4835298641951802" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="rear_right_wheel" type="continuous">
    <parent link="rear_right_lower_link" />
    <child link="rear_right_wheel_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
  </joint>
  <link name="front_left_upper_link">
    <inertial>
      <origin xyz="0.05313794913 0.0 0.0" rpy="0 0 0" />
      <mass value="0.2405472118" />
      <inertia ixx="2.9924960510000004e-05" ixy="0" ixz="0" iyy="0.0002992496051" iyz="0" izz="0.0002992496051" />
    </inertial>
  </link>
  <link name="front_left_lower_link">
    <inertial>
      <origin xyz="0.04101281719 0.0 0.0" rpy="0 0 0" />
      <mass value="0.5028172121" />
      <inertia ixx="6.600722172e-05" ixy="0" ixz="0" iyy="0.0006600722172" iyz="0" izz="0.0006600722172" />
    </inertial>
  </link>
  <link name="front_left_wheel_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.02619019578" />
      <inertia ixx="1.4620053437999999e-05" ixy="0" ixz="0" iyy="2.436675573e-05" iyz="0" izz="1.4620053437999999e-05" />
    </inertial>
  </link>
  <joint name="front_left_shoulder" type="revolute">
    <parent link="left_rocker" />
    <child link="front_left_upper_link" />
    <origin xyz="0.15 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-1.2566370614359172" upper="-0.2792526803190927" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="front_left_elbow" type="revolute">
    <parent link="front_left_upper_link" />
    <child link="front_left_lower_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-1.4835298641951802" upper="0.13439035240356337" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="front_left_wheel" type="continuous">
    <parent link="front_left_lower_link" />
    <child link="front_left_wheel_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
  </joint>
  <link name="front_right_upper_link">
    <inertial>
      <origin xyz="0.05313794913 0.0 0.0" rpy="0 0 0" />
      <mass value="0.2405472118" />
      <inertia ixx="2.9924960510000004e-05" ixy="0" ixz="0" iyy="0.0002992496051" iyz="0" izz="0.0002992496051" />
    </inertial>
  </link>
  <link name="front_right_lower_link">
    <inertial>
      <origin xyz="0.04101281719 0.0 0.0" rpy="0 0 0" />
      <mass value="0.5028172121" />
      <inertia ixx="6.600722172e-05" ixy="0" ixz="0" iyy="0.0006600722172" iyz="0" izz="0.0006600722172" />
    </inertial>
  </link>
  <link name="front_right_wheel_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.02619019578" />
      <inertia ixx="1.4620053437999999e-05" ixy="0" ixz="0" iyy="2.436675573e-05" iyz="0" izz="1.4620053437999999e-05" />
    </inertial>
  </link>
  <joint name="front_right_shoulder" type="revolute">
    <parent link="right_rocker" />
    <child link="front_right_upper_link" />
    <origin xyz="0.15 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-1.2566370614359172" upper="-0.2792526803190927" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="front_right_elbow" type="revolute">
    <parent link="front_right_upper_link" />
    <child link="front_right_lower_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
    <limit lower="-1.4835298641951802" upper="0.13439035240356337" effort="0.0" velocity="0.0" />
  </joint>
  <joint name="front_right_wheel" type="continuous">
    <parent link="front_right_lower_link" />
    <child link="front_right_wheel_link" />
    <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0 -1 0" />
  </joint>
  <link name="left_rocker">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.3" />
      <inertia ixx="0.0001" ixy="0.0" ixz="0.0" iyy="0.0059499999999999996" iyz="0.0" izz="0.0059499999999999996" />
    </inertial>
  </link>
  <joint name="differential_left" type="revolute">
    <parent link="body" />
    <child link="left_rocker" />
    <origin xyz="0.0 0.15 -0.02618613975" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.5235987755982988" upper="0.5235987755982988" effort="0.0" velocity="0.0" />
  </joint>
  <link name="right_rocker">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.3" />
      <inertia ixx="0.0001" ixy="0.0" ixz="0.0" iyy="0.0059499999999999996" iyz="0.0" izz="0.0059499999999999996" />
    </inertial>
  </link>
  <joint name="differential_right" type="revolute">
    <parent link="body" />
    <child link="right_rocker" />
    <origin xyz="0.0 -0.15 -0.02618613975" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.5235987755982988" upper="0.5235987755982988" effort="0.0" velocity="0.0" />
    <mimic joint="differential_left" multiplier="-1.0" offset="0.0" />
  </joint>
</robot>
