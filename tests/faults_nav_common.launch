<!-- Shared set-up of the navigation fault tests: navigation.launch on the simulated robot in the
     small test_room (robot at the origin, amcl told so) with the 360° lidar preset (the Kinect's
     57° view of a bare 4 m wall does not localise amcl well enough for these checks; the faults
     are not about the sensor), simulated time at half speed so that a
     loaded CI machine keeps up (tf ages and controller rates are in simulated time), and the
     faster move_base limits of the move_base rostests. -->
<launch>
  <arg name="real_time_factor" default="0.5"/>
  <arg name="sensor" default="lidar"/>
  <include file="$(find diffbot_bringup)/launch/navigation.launch">
    <arg name="sim" value="true"/>
    <arg name="world" value="test_room"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
  </include>
  <rosparam command="load" file="$(find diffbot_nav_py)/test/move_base_fast.yaml" ns="move_base"/>
</launch>
