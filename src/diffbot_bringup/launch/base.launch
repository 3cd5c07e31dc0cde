<!-- The base stack of the robot: wheel odometry (base_controller) from the firmware's rpm.
     On the robot this runs on the Raspberry Pi next to the serial link to the Arduino. -->
<launch>
  <arg name="sim" default="false" doc="true: no robot attached (the simulated firmware plugs in here)"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino"/>
  <node pkg="diffbot_base" type="base_controller" name="base_controller" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_controller.yaml"/>
  </node>
</launch>
