<!-- One mapping stage of the thesis experiments (run by thesis_experiments): the simulated robot
     with slam_gmapping (mapping.launch sim:=true), the scripted operator driving the tour by
     ground truth, and experiment_stage recording it and saving the map; the launch ends with it. -->
<launch>
  <arg name="world"/>
  <arg name="operator_params" doc="yaml with the operator's waypoints"/>
  <arg name="stage" default="true" doc="false: no experiment_stage (the e2e rostests run the stage in their test node)"/>
  <arg name="stage_params" default="" doc="yaml with experiment_stage's parameters"/>
  <include file="$(find diffbot_bringup)/launch/mapping.launch">
    <arg name="sim" value="true"/>
    <arg name="world" value="$(arg world)"/>
  </include>
  <node pkg="diffbot_nav_py" type="scripted_operator" name="scripted_operator" output="screen">
    <remap from="pose" to="base_pose_ground_truth"/>
    <rosparam command="load" file="$(arg operator_params)"/>
  </node>
  <node if="$(arg stage)" pkg="diffbot_nav_py" type="experiment_stage" name="experiment_stage" output="screen" required="true">
    <rosparam command="load" file="$(arg stage_params)"/>
  </node>
</launch>
