<!-- Navigation on a saved map (thesis §1.3.1, experiments 2 and 3): the robot (sim.launch or
     robot.launch), map_server with the map, amcl (amcl.launch) and move_base with the thesis
     configuration in config/. Goals: RViz "2D Nav Goal" (move_base_simple/goal) or the
     move_base action. -->
<launch>
  <arg name="sim" default="false" doc="true: the simulated robot in a world of maps/"/>
  <arg name="world" default="lobby" doc="simulation world (maps/WORLD.yaml)"/>
  <arg name="map" default="$(dirname)/../../../maps/$(arg world).yaml" doc="map_server yaml to navigate on"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (real robot)"/>
  <arg name="rviz" default="false" doc="start RViz (view_navigation.launch)"/>

  <include if="$(arg sim)" file="$(find diffbot_bringup)/launch/sim.launch">
    <arg name="world" value="$(arg world)"/>
  </include>
  <include unless="$(arg sim)" file="$(find diffbot_bringup)/launch/robot.launch">
    <arg name="port" value="$(arg port)"/>
  </include>

  <node pkg="diffbot_nav_py" type="map_server" name="map_server" args="$(arg map)" output="screen"/>

  <include file="$(find diffbot_bringup)/launch/amcl.launch"/>

  <node pkg="diffbot_nav_py" type="move_base" name="move_base" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/move_base.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="global_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="local_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/global_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/local_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_local_planner_params.yaml"/>
  </node>

  <include if="$(arg rviz)" file="$(find diffbot_bringup)/launch/view_navigation.launch"/>
</launch>
