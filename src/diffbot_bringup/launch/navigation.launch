<!-- Navigation on a saved map (thesis §1.3.1, experiments 2 and 3): the robot (sim.launch or
     robot.launch), map_server with the map, amcl (amcl.launch) and move_base with the thesis
     configuration in config/. Goals: RViz "2D Nav Goal" (move_base_simple/goal) or the
     move_base action. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="sim" default="false" doc="true: the simulated robot in a world of maps/"/>
  <arg name="world" default="lobby" doc="simulation world (maps/WORLD.yaml)"/>
  <arg name="map" default="$(dirname)/../../../maps/$(arg world).yaml" doc="map_server yaml to navigate on"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (real robot)"/>
  <arg name="rviz" default="false" doc="start RViz (view_navigation.launch)"/>
  <arg name="sensor" default="kinect" doc="sim: kinect (depth image -> scan) or lidar (360° preset)"/>
  <arg name="real_time_factor" default="1.0" doc="sim: simulated seconds per wall second"/>
  <arg name="safety" default="true"
       doc="velocity_smoother + collision_monitor between move_base and the base (docs/safety.md)"/>
  <arg name="auto_localizer" default="true"
       doc="auto_localizer: `rosservice call /localize` finds the robot on the map without a pose (docs/localization.md)"/>
  <arg name="relocalize" default="false"
       doc="auto_localizer localises again when the scans stop fitting at amcl's estimate (a kidnapped robot); off by default: it can fire on an unmapped obstacle (docs/localization.md)"/>

  <include if="$(arg sim)" file="$(find diffbot_bringup)/launch/sim.launch">
    <arg name="world" value="$(arg world)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
  </include>
  <include unless="$(arg sim)" file="$(find diffbot_bringup)/launch/robot.launch">
    <arg name="port" value="$(arg port)"/>
  </include>

  <node pkg="diffbot_nav_py" type="map_server" name="map_server" machine="laptop" args="$(arg map)" output="screen"/>

  <include file="$(find diffbot_bringup)/launch/amcl.launch"/>

  <!-- with the safety layer: move_base -> cmd_vel_nav -> velocity_smoother -> cmd_vel_smoothed
       -> collision_monitor -> cmd_vel (the base) -->
  <node pkg="diffbot_nav_py" type="move_base" name="move_base" machine="laptop" output="screen">
    <remap if="$(arg safety)" from="cmd_vel" to="cmd_vel_nav"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/move_base.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="global_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="local_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/global_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/local_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_local_planner_params.yaml"/>
  </node>

  <!-- its turns and legs go through the safety layer like move_base's commands -->
  <node if="$(arg auto_localizer)" pkg="diffbot_nav_py" type="auto_localizer" name="auto_localizer" machine="laptop" output="screen">
    <param name="monitor" value="$(arg relocalize)"/>
    <remap if="$(arg safety)" from="cmd_vel" to="cmd_vel_nav"/>
  </node>

  <group if="$(arg safety)">
    <node pkg="diffbot_nav_py" type="velocity_smoother" name="velocity_smoother" machine="robot" output="screen">
      <rosparam command="load" file="$(find diffbot_bringup)/config/velocity_smoother.yaml"/>
      <remap from="cmd_vel_in" to="cmd_vel_nav"/>
      <remap from="cmd_vel_out" to="cmd_vel_smoothed"/>
    </node>
    <node pkg="diffbot_nav_py" type="collision_monitor" name="collision_monitor" machine="robot" output="screen">
      <rosparam command="load" file="$(find diffbot_bringup)/config/collision_monitor.yaml"/>
      <remap from="cmd_vel_in" to="cmd_vel_smoothed"/>
      <remap from="cmd_vel_out" to="cmd_vel"/>
    </node>
  </group>

  <include if="$(arg rviz)" file="$(find diffbot_bringup)/launch/view_navigation.launch"/>
</launch>
