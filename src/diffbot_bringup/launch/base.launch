<!-- The base stack of the robot: the rosserial link to the Arduino (serial_node) and wheel
     odometry (base_controller) from the firmware's rpm. On the robot this runs on the Raspberry Pi.
     sim:=true replaces the Arduino by firmware_sim on a pseudo-terminal; serial_node and
     base_controller run unchanged (docs/hardware.md). -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="sim" default="false" doc="true: no robot attached; firmware_sim plays the Arduino on a pty"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (sim: ignored)"/>
  <arg name="hardware_link" default="true" doc="false: no serial_node/firmware_sim (rpm comes from elsewhere)"/>
  <arg name="sim_port" default="/tmp/diffbot_$(anon firmware_sim)" doc="sim: the pty symlink firmware_sim creates"/>
  <group if="$(arg hardware_link)">
    <node if="$(arg sim)" pkg="diffbot_base" type="firmware_sim" name="firmware_sim" machine="robot" output="screen">
      <param name="port" value="$(arg sim_port)"/>
    </node>
    <node pkg="diffbot_base" type="serial_node" name="serial_node" machine="robot" output="screen" respawn="true">
      <param name="port" value="$(arg sim_port)" if="$(arg sim)"/>
      <param name="port" value="$(arg port)" unless="$(arg sim)"/>
      <param name="baud" value="57600"/>
    </node>
  </group>
  <node pkg="diffbot_base" type="base_controller" name="base_controller" machine="robot" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_controller.yaml"/>
  </node>
</launch>
