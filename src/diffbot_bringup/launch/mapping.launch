<!-- Build a map (thesis §4.2, experiment 1): the robot (robot.launch) or the simulated robot
     (sim.launch, sim:=true) with slam_gmapping (config/gmapping.yaml), optionally RViz.
     Drive it around (teleop, or the scripted operator), then save the map as in the thesis:
         rosrun diffbot_nav_py map_saver -f ~/mymap
     (docs/slam.md). -->
<launch>
  <include file="$(find diffbot_bringup)/launch/machines.launch"/>
  <arg name="sim" default="false" doc="true: the simulated robot instead of the real one"/>
  <arg name="world" default="lobby" doc="simulated world (maps/WORLD.yaml), used when sim:=true"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (real robot)"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/mapping.rviz"/>

  <include if="$(arg sim)" file="$(find diffbot_bringup)/launch/sim.launch">
    <arg name="world" value="$(arg world)"/>
  </include>
  <include unless="$(arg sim)" file="$(find diffbot_bringup)/launch/robot.launch">
    <arg name="port" value="$(arg port)"/>
  </include>

  <node pkg="diffbot_nav_py" type="slam_gmapping" name="slam_gmapping" machine="laptop" output="screen">
    <rosparam command="load" file="$(find diffbot_bringup)/config/gmapping.yaml"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" machine="laptop"
        args="-d $(find diffbot_bringup)/rviz/mapping.rviz"/>
</launch>
