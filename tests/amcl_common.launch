<!-- Shared set-up of the amcl bag rostests (amcl_*.test): sim time, map_server with the world the
     bag was recorded in, amcl with the robot's config/amcl.yaml, seed 1. By default the sensor
     model is pinned to the beam model with 30 beams (whatever config/amcl.yaml says: with the
     likelihood field the simulated Kinect's 57° / 4 m view leaves the estimate wandering by
     0.3-0.6 m, docs/testing.md "AMCL"); sensor_override:=false keeps config/amcl.yaml's own
     sensor model (amcl_lobby_global.test). The test node (check_amcl_bag.py) plays the bag
     itself, paced on amcl. -->
<launch>
  <arg name="world" default="lobby"/>
  <arg name="initial_pose_x" default="0.0"/>
  <arg name="initial_pose_y" default="0.0"/>
  <arg name="initial_pose_a" default="0.0"/>
  <arg name="sensor_override" default="true"/>
  <arg name="laser_model_type" default="beam"/>
  <arg name="laser_max_beams" default="30"/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="diffbot_nav_py" type="map_server" name="map_server"
        args="$(find diffbot_tests)/../maps/$(arg world).yaml"/>
  <node pkg="diffbot_nav_py" type="amcl" name="amcl" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/amcl.yaml"/>
    <param name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <param name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <param name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <param if="$(arg sensor_override)" name="laser_model_type" value="$(arg laser_model_type)"/>
    <param if="$(arg sensor_override)" name="laser_max_beams" value="$(arg laser_max_beams)"/>
    <param name="seed" value="1"/>
  </node>
</launch>
