<!-- Shared set-up of the amcl bag rostests: sim time, map_server with the test room, amcl with
     the robot's config/amcl.yaml (plus overrides); the test node plays the bag itself. -->
<launch>
  <arg name="initial_pose_x" default="0.0"/>
  <arg name="initial_pose_y" default="0.0"/>
  <arg name="initial_pose_a" default="0.0"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="diffbot_nav_py" type="map_server" name="map_server"
        args="$(find diffbot_nav_py)/test/amcl_data/room.yaml"/>
  <node pkg="diffbot_nav_py" type="amcl" name="amcl" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/amcl.yaml"/>
    <param name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <param name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <param name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <param name="seed" value="1"/>
  </node>
</launch>
