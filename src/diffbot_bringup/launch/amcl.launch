<!-- Localisation half of navigation.launch: the amcl replacement (diffbot_nav_py) with the
     robot's config/amcl.yaml. An include file: map_server (static_map) and the robot's scan,
     odom -> base_link and base_link -> camera_depth_frame come from elsewhere. Start with
     `rosservice call /global_localization "{}"` as in the thesis, or give an initial pose. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="scan_topic" default="scan" doc="the LaserScan to localise with"/>
  <arg name="initial_pose_x" default="0.0" doc="[m] map frame"/>
  <arg name="initial_pose_y" default="0.0" doc="[m] map frame"/>
  <arg name="initial_pose_a" default="0.0" doc="[rad] map frame"/>
  <node pkg="diffbot_nav_py" type="amcl" name="amcl" machine="laptop" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/amcl.yaml"/>
    <param name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <param name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <param name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <remap from="scan" to="$(arg scan_topic)"/>
  </node>
</launch>
