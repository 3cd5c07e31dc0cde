<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>diffbot_tests</name>
  <version>0.1.0</version>
  <description>Test-only package: end-to-end rostest suites of the diffbot workspace.</description>
  <maintainer email="dev@diffbot.invalid">diffbot developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <test_depend>rostest</test_depend>
  <test_depend>diffbot_base</test_depend>
  <test_depend>diffbot_bringup</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <architecture_independent/>
  </export>
</package>
