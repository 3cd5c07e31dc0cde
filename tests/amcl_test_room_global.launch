<!-- Manual check, not in CI (the live amcl drops scans under load and then misses the tolerances;
     docs/testing.md, "AMCL"): rostest diffbot_tests amcl_test_room_global.launch
     Global localisation: /global_localization (5000 uniform particles over the test room's free
     space), then bags/amcl_test_room_kinect.bag: a full turn on the spot and a loop round the
     pillar (the one thing that breaks the room's symmetry). Checked at every ground-truth stamp
     from 20 s of bag time on. -->
<launch>
  <include file="$(find diffbot_tests)/amcl_common.launch">
    <arg name="world" value="test_room"/>
  </include>
  <test test-name="amcl_test_room_global_test" pkg="diffbot_tests" type="check_amcl_bag.py" time-limit="150.0">
    <param name="bag" value="$(find diffbot_tests)/bags/amcl_test_room_kinect.bag"/>
    <param name="rate" value="2.0"/>
    <param name="global_localization" value="true"/>
    <param name="check_after" value="20.0"/>
    <param name="tol_d" value="0.15"/>
    <param name="tol_a" value="0.1"/>
  </test>
</launch>
