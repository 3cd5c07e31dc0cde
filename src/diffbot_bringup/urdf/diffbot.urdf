<?xml version="1.0"?>
<!-- The diffbot robot (thesis §3.1–3.4), plain URDF (Debian has no xacro).
     base_link: on the floor, midway between the wheel contact points (odometry publishes
     odom -> base_link in the floor plane), x forward, y left, z up (REP-103).
     Chassis 0.30 x 0.25 x 0.075 m; drive wheels D 0.100 m, 35 mm wide, track 0.23 m; ball
     casters front and rear; Kinect on a mast, its optical centre 0.27 m above the top plate
     (the thesis: 0.25-0.35 m). All joints are fixed: nothing publishes wheel joint states, and a
     fixed joint keeps the model whole in RViz on both the real and the simulated robot. -->
<robot name="diffbot">
  <material name="body"><color rgba="0.20 0.35 0.60 1.0"/></material>
  <material name="rubber"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="metal"><color rgba="0.70 0.70 0.72 1.0"/></material>
  <material name="kinect"><color rgba="0.12 0.12 0.12 1.0"/></material>

  <link name="base_link"/>

  <link name="chassis_link">
    <visual>
      <geometry><box size="0.30 0.25 0.075"/></geometry>
      <material name="body"/>
    </visual>
    <collision><geometry><box size="0.30 0.25 0.075"/></geometry></collision>
    <inertial>
      <mass value="3.0"/>
      <inertia ixx="0.0170" ixy="0" ixz="0" iyy="0.0239" iyz="0" izz="0.0381"/>
    </inertial>
  </link>
  <!-- chassis from 0.030 m to 0.105 m above the floor: the top plate is at z = 0.105 -->
  <joint name="chassis_joint" type="fixed">
    <parent link="base_link"/>
    <child link="chassis_link"/>
    <origin xyz="0 0 0.0675" rpy="0 0 0"/>
  </joint>

  <link name="left_wheel_link">
    <visual>
      <geometry><cylinder radius="0.05" length="0.035"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision><geometry><cylinder radius="0.05" length="0.035"/></geometry></collision>
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="0.00007" ixy="0" ixz="0" iyy="0.00007" iyz="0" izz="0.000125"/>
    </inertial>
  </link>
  <joint name="left_wheel_joint" type="fixed">
    <parent link="base_link"/>
    <child link="left_wheel_link"/>
    <origin xyz="0 0.115 0.05" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <link name="right_wheel_link">
    <visual>
      <geometry><cylinder radius="0.05" length="0.035"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision><geometry><cylinder radius="0.05" length="0.035"/></geometry></collision>
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="0.00007" ixy="0" ixz="0" iyy="0.00007" iyz="0" izz="0.000125"/>
    </inertial>
  </link>
  <joint name="right_wheel_joint" type="fixed">
    <parent link="base_link"/>
    <child link="right_wheel_link"/>
    <origin xyz="0 -0.115 0.05" rpy="-1.5707963267948966 0 0"/>
  </joint>

  <link name="front_caster_link">
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="metal"/>
    </visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="front_caster_link"/>
    <origin xyz="0.12 0 0.015" rpy="0 0 0"/>
  </joint>

  <link name="rear_caster_link">
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="metal"/>
    </visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rear_caster_link"/>
    <origin xyz="-0.12 0 0.015" rpy="0 0 0"/>
  </joint>

  <!-- the Kinect mast: from the top plate (z 0.105) to under the Kinect -->
  <link name="kinect_mast_link">
    <visual>
      <geometry><cylinder radius="0.012" length="0.235"/></geometry>
      <material name="metal"/>
    </visual>
  </link>
  <joint name="kinect_mast_joint" type="fixed">
    <parent link="base_link"/>
    <child link="kinect_mast_link"/>
    <origin xyz="0.10 0 0.2225" rpy="0 0 0"/>
  </joint>

  <!-- camera_link: the Kinect's body centre, 0.27 m above the top plate -->
  <link name="camera_link">
    <visual>
      <origin xyz="-0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.065 0.28 0.07"/></geometry>
      <material name="kinect"/>
    </visual>
    <collision>
      <origin xyz="-0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.065 0.28 0.07"/></geometry>
    </collision>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="camera_link"/>
    <origin xyz="0.10 0 0.375" rpy="0 0 0"/>
  </joint>

  <!-- the depth (IR) camera, 2 cm right of the body centre as in freenect/openni; x forward -->
  <link name="camera_depth_frame"/>
  <joint name="camera_depth_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_depth_frame"/>
    <origin xyz="0 -0.02 0" rpy="0 0 0"/>
  </joint>

  <!-- optical convention: z forward, x right, y down -->
  <link name="camera_depth_optical_frame"/>
  <joint name="camera_depth_optical_joint" type="fixed">
    <parent link="camera_depth_frame"/>
    <child link="camera_depth_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- the RGB camera, for completeness of the Kinect's frames -->
  <link name="camera_rgb_frame"/>
  <joint name="camera_rgb_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_rgb_frame"/>
    <origin xyz="0 -0.045 0" rpy="0 0 0"/>
  </joint>
  <link name="camera_rgb_optical_frame"/>
  <joint name="camera_rgb_optical_joint" type="fixed">
    <parent link="camera_rgb_frame"/>
    <child link="camera_rgb_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- optional 360° laser (the thesis's future work; lidar_sim, sensor:=lidar), on the Kinect -->
  <link name="laser">
    <visual>
      <geometry><cylinder radius="0.035" length="0.04"/></geometry>
      <material name="kinect"/>
    </visual>
  </link>
  <joint name="laser_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="laser"/>
    <origin xyz="-0.02 0 0.06" rpy="0 0 0"/>
  </joint>
</robot>
