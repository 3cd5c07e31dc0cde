<!-- firmware_sim <-pty-> serial_node -> base_controller: the simulated robot's hardware path. -->
<launch>
  <arg name="port" default="/tmp/diffbot_$(anon fwsim)"/>
  <node pkg="diffbot_base" type="firmware_sim" name="firmware_sim" output="screen">
    <param name="port" value="$(arg port)"/>
  </node>
  <node pkg="diffbot_base" type="serial_node" name="serial_node" output="screen">
    <param name="port" value="$(arg port)"/>
    <param name="baud" value="57600"/>
  </node>
  <node pkg="diffbot_base" type="base_controller" name="base_controller" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_controller.yaml"/>
  </node>
</launch>
