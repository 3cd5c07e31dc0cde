<!-- The operator's view while navigating (run on the laptop): RViz with rviz/navigation.rviz:
     2D Pose Estimate -> initialpose, 2D Nav Goal -> move_base_simple/goal. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <node pkg="rviz" type="rviz" name="rviz" machine="laptop" args="-d $(find diffbot_bringup)/rviz/navigation.rviz" required="true"/>
</launch>
