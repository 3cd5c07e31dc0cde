<!-- Manual check, not in CI (the live amcl drops scans under load and then misses the tolerances;
     docs/testing.md, "AMCL"): rostest diffbot_tests amcl_test_room_kidnap.launch
     Kidnapping (as upstream amcl's kidnapped tests): the robot starts at a known pose in the test
     room and at 30 s is lifted to the room's north-west corner (bags/amcl_test_room_kidnap.bag:
     sim reset to another pose while the odometry goes on), where it turns on the spot once and
     goes on. amcl (config/amcl.yaml: augmented MCL, recovery_alpha_slow 0.001 / fast 0.1) must
     track before the kidnapping and find the robot again after it. -->
<launch>
  <include file="$(find diffbot_tests)/amcl_common.launch">
    <arg name="world" value="test_room"/>
  </include>
  <test test-name="amcl_test_room_kidnap_test" pkg="diffbot_tests" type="check_amcl_bag.py" time-limit="150.0">
    <param name="bag" value="$(find diffbot_tests)/bags/amcl_test_room_kidnap.bag"/>
    <param name="rate" value="2.0"/>
    <rosparam param="windows">[[2.0, 29.9], [60.0, 136.0]]</rosparam>
    <param name="tol_d" value="0.15"/>
    <param name="tol_a" value="0.1"/>
  </test>
</launch>
