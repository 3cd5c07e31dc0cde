<!-- Build a map (thesis §4.2, experiment 1): the robot (robot.launch) or the simulated robot
     (sim.launch, sim:=true) with slam_gmapping (config/gmapping.yaml) or, slam:=karto, the
     loop-closing graph SLAM slam_karto (config/slam_karto.yaml), optionally RViz.
     Drive it around (teleop, or the scripted operator), then save the map as in the thesis:
         rosrun diffbot_nav_py map_saver -f ~/mymap
     (docs/slam.md). -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="sim" default="false" doc="true: the simulated robot instead of the real one"/>
  <arg name="world" default="lobby" doc="simulated world (maps/WORLD.yaml), used when sim:=true"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (real robot)"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/mapping.rviz"/>
  <arg name="slam" default="gmapping" doc="gmapping (slam_gmapping) or karto (slam_karto: graph SLAM with loop closure)"/>
  <arg name="teleop" default="none"
       doc="who drives: none (bring your own), keyboard (teleop_twist_keyboard in its own terminal),
            joystick (teleop_joy.launch), scripted (scripted_operator on the world's tour)"/>
  <arg name="joy_dev" default="/dev/input/js0" doc="teleop:=joystick: the joystick device"/>
  <arg name="keyboard_prefix" default="xterm -e"
       doc="teleop:=keyboard: terminal the keyboard node runs in (it needs a tty; Debian: xterm)"/>
  <arg name="tour_file" default="$(find diffbot_bringup)/config/experiments.yaml"
       doc="teleop:=scripted: yaml with mapping.WORLD.tour (the thesis experiments' tours)"/>

  <include if="$(arg sim)" file="$(find diffbot_bringup)/launch/sim.launch">
    <arg name="world" value="$(arg world)"/>
  </include>
  <include unless="$(arg sim)" file="$(find diffbot_bringup)/launch/robot.launch">
    <arg name="port" value="$(arg port)"/>
  </include>

  <node if="$(eval slam == 'gmapping')" pkg="diffbot_nav_py" type="slam_gmapping" name="slam_gmapping"
        machine="laptop" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/gmapping.yaml"/>
  </node>
  <node if="$(eval slam == 'karto')" pkg="diffbot_nav_py" type="slam_karto" name="slam_karto"
        machine="laptop" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/slam_karto.yaml"/>
  </node>
  <!-- a misspelt slam stops the launch with this name in its error message -->
  <arg name="slam_checked" value="$(eval slam in ('gmapping', 'karto') or slam_must_be_gmapping_or_karto)"/>

  <!-- teleop choice (issue 5): the robot stops by itself when cmd_vel goes quiet (watchdogs) -->
  <node if="$(eval teleop == 'keyboard')" pkg="diffbot_nav_py" type="teleop_twist_keyboard"
        name="teleop_twist_keyboard" machine="laptop" output="screen" launch-prefix="$(arg keyboard_prefix)">
    <param name="speed" value="0.15"/>
    <param name="turn" value="0.5"/>
    <param name="key_timeout" value="0.5"/>
    <param name="repeat_rate" value="10.0"/>
  </node>
  <include if="$(eval teleop == 'joystick')" file="$(find diffbot_bringup)/launch/teleop_joy.launch">
    <arg name="dev" value="$(arg joy_dev)"/>
  </include>
  <!-- the scripted operator steers by the simulator's ground truth (an operator watching the
       robot); on the real robot it follows odom -->
  <node if="$(eval teleop == 'scripted')" pkg="diffbot_nav_py" type="scripted_operator"
        name="scripted_operator" machine="laptop" output="screen">
    <remap if="$(arg sim)" from="pose" to="base_pose_ground_truth"/>
    <remap unless="$(arg sim)" from="pose" to="odom"/>
    <param name="tour_file" value="$(arg tour_file)"/>
    <param name="tour_world" value="$(arg world)"/>
  </node>
  <!-- a misspelt teleop stops the launch with this name in its error message -->
  <arg name="teleop_checked"
       value="$(eval teleop in ('none', 'keyboard', 'joystick', 'scripted') or teleop_must_be_none_keyboard_joystick_or_scripted)"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" machine="laptop"
        args="-d $(find diffbot_bringup)/rviz/mapping.rviz"/>
</launch>
