<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>diffbot_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, thesis configuration, URDF and RViz set-up of the diffbot robot.</description>
  <maintainer email="dev@diffbot.invalid">diffbot developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>diffbot_base</exec_depend>
  <exec_depend>diffbot_nav_py</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>

  <export>
    <architecture_independent/>
  </export>
</package>
