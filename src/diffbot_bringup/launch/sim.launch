<!-- The whole simulated robot (docs/simulation.md): the real base stack on a simulated
     Arduino (base.launch sim:=true: firmware_sim + serial_node + base_controller), the world
     simulator (ground truth, collisions, /clock), the simulated Kinect -> depthimage_to_laserscan
     (or the 360° lidar preset), and robot_state_publisher with the URDF.
     Result: cmd_vel in; odom, tf odom -> base_link -> ... -> camera_depth_frame, scan out. -->
<launch>
  <arg name="world" default="lobby" doc="a world in maps/: lobby, room_corridor, office_loop, open_hall, test_room"/>
  <arg name="world_file" default="$(dirname)/../../../maps/$(arg world).yaml" doc="or any map_server yaml"/>
  <arg name="sensor" default="kinect" doc="kinect (depth image -> scan) or lidar (360° preset)"/>
  <arg name="x" default="0.0"/>
  <arg name="y" default="0.0"/>
  <arg name="yaw" default="0.0"/>
  <arg name="slip" default="false" doc="random wheel slip: odometry drifts from ground truth"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="use_sim_time" default="true"/>
  <arg name="kinect_width" default="160" doc="simulated depth image size (Kinect: 640 x 480)"/>
  <arg name="kinect_height" default="120"/>
  <arg name="scan_height" default="10" doc="depth image rows merged into the scan"/>
  <arg name="base" default="true" doc="false: no base stack (tests that drive sim/wheel_rpm themselves)"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <include if="$(arg base)" file="$(find diffbot_bringup)/launch/base.launch">
    <arg name="sim" value="true"/>
  </include>

  <param name="robot_description" textfile="$(find diffbot_bringup)/urdf/diffbot.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

  <node pkg="diffbot_nav_py" type="sim_world" name="sim_world" output="screen">
    <param name="world" value="$(arg world_file)"/>
    <param name="initial_pose_x" value="$(arg x)"/>
    <param name="initial_pose_y" value="$(arg y)"/>
    <param name="initial_pose_a" value="$(arg yaw)"/>
    <param name="slip" value="$(arg slip)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>

  <group if="$(eval sensor == 'kinect')">
    <node pkg="diffbot_nav_py" type="kinect_sim" name="kinect_sim" output="screen">
      <param name="world" value="$(arg world_file)"/>
      <param name="width" value="$(arg kinect_width)"/>
      <param name="height" value="$(arg kinect_height)"/>
    </node>
    <node pkg="diffbot_nav_py" type="depthimage_to_laserscan" name="depthimage_to_laserscan" output="screen">
      <remap from="image" to="camera/depth/image_raw"/>
      <rosparam command="load" file="$(find diffbot_bringup)/config/depthimage_to_laserscan.yaml"/>
      <param name="scan_height" value="$(arg scan_height)"/>
    </node>
  </group>
  <node if="$(eval sensor == 'lidar')" pkg="diffbot_nav_py" type="lidar_sim" name="lidar_sim" output="screen">
    <param name="world" value="$(arg world_file)"/>
  </node>
</launch>
