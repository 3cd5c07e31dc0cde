<!-- Shared set-up of the base_controller rostests: the node with the thesis yaml, plus overrides. -->
<launch>
  <arg name="use_imu" default="false"/>
  <arg name="alpha" default="0.0"/>
  <arg name="linear_scale_positive" default="1.0"/>
  <arg name="linear_scale_negative" default="1.0"/>
  <arg name="angular_scale_positive" default="1.0"/>
  <arg name="angular_scale_negative" default="1.0"/>
  <node pkg="diffbot_base" type="base_controller" name="base_controller" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/base_controller.yaml"/>
    <param name="use_imu" value="$(arg use_imu)"/>
    <param name="alpha" value="$(arg alpha)"/>
    <param name="linear_scale_positive" value="$(arg linear_scale_positive)"/>
    <param name="linear_scale_negative" value="$(arg linear_scale_negative)"/>
    <param name="angular_scale_positive" value="$(arg angular_scale_positive)"/>
    <param name="angular_scale_negative" value="$(arg angular_scale_negative)"/>
  </node>
</launch>
