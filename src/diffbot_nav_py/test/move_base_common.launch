<!-- Shared set-up of the move_base rostests: the kinematic stand-in and move_base with the
     thesis configuration of diffbot_bringup/config (overrides per test through args). -->
<launch>
  <arg name="world" default="room"/>
  <arg name="x" default="1.0"/>
  <arg name="y" default="1.0"/>
  <arg name="obstacles" default="[]"/>
  <arg name="fast" default="true" doc="thesis config with faster limits (keeps the rostests short)"/>
  <arg name="fast_rotation" default="false" doc="quicker in-place rotation (recovery tests)"/>
  <node pkg="diffbot_nav_py" type="move_base_standin.py" name="standin" output="screen">
    <param name="world" value="$(arg world)"/>
    <param name="x" value="$(arg x)"/>
    <param name="y" value="$(arg y)"/>
    <rosparam param="obstacles" subst_value="true">$(arg obstacles)</rosparam>
  </node>
  <node pkg="diffbot_nav_py" type="move_base" name="move_base" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/move_base.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="global_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/costmap_common_params.yaml" ns="local_costmap"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/global_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/local_costmap_params.yaml"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_local_planner_params.yaml"/>
    <rosparam if="$(arg fast)" command="load" file="$(find diffbot_nav_py)/test/move_base_fast.yaml"/>
    <rosparam if="$(arg fast_rotation)" command="load" file="$(find diffbot_nav_py)/test/move_base_fast_rotation.yaml"/>
  </node>
</launch>
