<!-- Manual integration check, not in CI (slow and CPU-heavy: the whole simulated robot):
       rostest diffbot_nav_py amcl_sim.launch
     amcl.launch on the simulated robot (sim.launch, world test_room, Kinect) with map_server on
     the world's map: a known initial pose 0.2 m off, a scripted drive, tf map -> base_link
     against ground truth. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/sim.launch">
    <arg name="world" value="test_room"/>
    <arg name="x" value="0.0"/>
    <arg name="y" value="0.0"/>
    <arg name="yaw" value="0.0"/>
  </include>
  <node pkg="diffbot_nav_py" type="map_server" name="map_server"
        args="$(find diffbot_bringup)/../../maps/test_room.yaml"/>
  <include file="$(find diffbot_bringup)/launch/amcl.launch">
    <arg name="initial_pose_x" value="0.15"/>
    <arg name="initial_pose_y" value="-0.1"/>
    <arg name="initial_pose_a" value="0.05"/>
  </include>
  <test test-name="amcl_sim" pkg="diffbot_nav_py" type="rostest_amcl_sim.py" time-limit="120.0">
    <param name="tol_d" value="0.2"/>
    <param name="tol_a" value="0.1"/>
  </test>
</launch>
