<!-- The operator's view while mapping (run on the laptop): RViz with rviz/mapping.rviz. -->
<launch>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find diffbot_bringup)/rviz/mapping.rviz" required="true"/>
</launch>
