<!-- Shared set-up of the amcl bag rostests: sim time, map_server with the world the bag was
     recorded in (the thesis's elevator lobby), amcl with the robot's config/amcl.yaml plus one
     override: the beam sensor model with 30 beams. With config/amcl.yaml's likelihood_field
     (upstream's flat 1 + sum pz^3 weighting) the simulated Kinect's 57° / 4 m view of the 10 x 7 m
     lobby leaves the estimate wandering by 0.3-0.6 m even on perfect odometry, and global
     localisation on these bags converges to a wrong pose (docs/testing.md); the beam model holds
     it within 0.11 m. The test node (check_amcl_bag.py) plays the bag itself. -->
<launch>
  <arg name="world" default="lobby"/>
  <arg name="initial_pose_x" default="0.0"/>
  <arg name="initial_pose_y" default="0.0"/>
  <arg name="initial_pose_a" default="0.0"/>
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
    <param name="laser_model_type" value="$(arg laser_model_type)"/>
    <param name="laser_max_beams" value="$(arg laser_max_beams)"/>
    <param name="seed" value="1"/>
  </node>
</launch>
