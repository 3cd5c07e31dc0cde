<!-- The real robot (on the Raspberry Pi): the base stack on the Arduino (base.launch), the
     Kinect through libfreenect -> depthimage_to_laserscan, and robot_state_publisher. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino"/>
  <arg name="device_index" default="0" doc="which Kinect (libfreenect index)"/>
  <arg name="scan_height" default="10" doc="depth image rows merged into the scan (of 480)"/>

  <include file="$(find diffbot_bringup)/launch/base.launch">
    <arg name="sim" value="false"/>
    <arg name="port" value="$(arg port)"/>
  </include>

  <param name="robot_description" textfile="$(find diffbot_bringup)/urdf/diffbot.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher" machine="robot"/>

  <node pkg="diffbot_nav_py" type="kinect_freenect" name="kinect_freenect" machine="robot" output="screen">
    <param name="device_index" value="$(arg device_index)"/>
  </node>
  <node pkg="diffbot_nav_py" type="depthimage_to_laserscan" name="depthimage_to_laserscan" machine="robot" output="screen">
    <remap from="image" to="camera/depth/image_raw"/>
    <rosparam command="load" file="$(find diffbot_bringup)/config/depthimage_to_laserscan.yaml"/>
    <param name="scan_height" value="$(arg scan_height)"/>
  </node>
</launch>
