<!-- The operator's view while mapping (run on the laptop): RViz with rviz/mapping.rviz. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <node pkg="rviz" type="rviz" name="rviz" machine="laptop" args="-d $(find diffbot_bringup)/rviz/mapping.rviz" required="true"/>
</launch>
