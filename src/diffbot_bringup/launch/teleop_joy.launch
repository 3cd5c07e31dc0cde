<!-- Joystick teleoperation (thesis §4.2.2, driving while mapping): joy_node on the joystick
     device and teleop_twist_joy -> cmd_vel while the dead-man button is held. Speeds default to
     the thesis planner's limits (0.15 m/s, 0.25 rad/s; turbo 0.5 m/s, 1 rad/s). -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="dev" default="/dev/input/js0"/>
  <arg name="enable_button" default="0" doc="dead-man button index (hold to drive)"/>
  <arg name="turbo_button" default="1"/>
  <node pkg="diffbot_nav_py" type="joy_node" name="joy_node" machine="laptop" output="screen">
    <param name="dev" value="$(arg dev)"/>
    <param name="deadzone" value="0.1"/>
    <param name="autorepeat_rate" value="20.0"/>
  </node>
  <node pkg="diffbot_nav_py" type="teleop_twist_joy" name="teleop_twist_joy" machine="laptop" output="screen">
    <param name="enable_button" value="$(arg enable_button)"/>
    <param name="enable_turbo_button" value="$(arg turbo_button)"/>
    <rosparam>
      axis_linear: {x: 1}
      scale_linear: {x: 0.15}
      scale_linear_turbo: {x: 0.5}
      axis_angular: {yaw: 0}
      scale_angular: {yaw: 0.25}
      scale_angular_turbo: {yaw: 1.0}
      joy_timeout: 0.5
    </rosparam>
  </node>
</launch>
