<!-- One navigation stage of the thesis experiments (run by thesis_experiments): the simulated
     robot with map_server + amcl + move_base on the saved map (navigation.launch sim:=true), and
     experiment_stage: global localisation, goals, the unknown obstacle; the launch ends with it. -->
<launch>
  <arg name="world"/>
  <arg name="map" doc="the saved SLAM map (yaml)"/>
  <arg name="stage" default="true" doc="false: no experiment_stage (the e2e rostests run the stage in their test node)"/>
  <arg name="stage_params" default=""/>
  <arg name="real_time_factor" default="1.0" doc="simulated seconds per wall second"/>
  <arg name="safety" default="true" doc="false: move_base drives the base without the safety layer"/>
  <include file="$(find diffbot_bringup)/launch/navigation.launch">
    <arg name="sim" value="true"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="safety" value="$(arg safety)"/>
  </include>
  <node if="$(arg stage)" pkg="diffbot_nav_py" type="experiment_stage" name="experiment_stage" output="screen" required="true">
    <rosparam command="load" file="$(arg stage_params)"/>
    <!-- the turn for global localisation goes through the safety layer like move_base's commands -->
  </node>
</launch>
