<!-- Main job until the simulated robot exists: the base stack driven by a scripted wheel-speed
     input (a 1 m square); scripted_rpm logs the odom pose against the exact arc, then the launch ends. -->
<launch>
  <include file="$(find diffbot_bringup)/launch/base.launch">
    <arg name="hardware_link" value="false"/>
  </include>
  <node pkg="diffbot_base" type="scripted_rpm" name="scripted_rpm" output="screen" required="true"/>
</launch>
