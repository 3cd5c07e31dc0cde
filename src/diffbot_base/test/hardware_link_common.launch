<!-- firmware_sim <-pty-> serial_node -> base_controller: the simulated robot's hardware path,
     exactly as diffbot_bringup/base.launch starts it with sim:=true. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/base.launch">
    <arg name="sim" value="true"/>
  </include>
</launch>
