<!-- Manual check, not in CI (the live amcl drops scans under load and then misses the tolerances;
     docs/testing.md, "AMCL"): rostest diffbot_tests amcl_lobby_track.launch
     Known initial pose, 0.2 m / 0.1 rad off the truth: amcl (config/amcl.yaml) tracks the
     simulated robot's Kinect drive through the lobby (bags/amcl_lobby_kinect.bag: a turn on the
     spot, then a tour; wheel odometry from base_controller drifts ~0.5 m). Checked at every
     ground-truth stamp: within 0.3 m / 0.2 rad from 10 s on, within 0.15 m / 0.1 rad from 40 s
     on (once the first leg has shown the Kinect the east wall and the pillars). -->
<launch>
  <include file="$(find diffbot_tests)/amcl_common.launch">
    <arg name="initial_pose_x" value="0.15"/>
    <arg name="initial_pose_y" value="-0.13"/>
    <arg name="initial_pose_a" value="0.1"/>
  </include>
  <test test-name="amcl_lobby_track_test" pkg="diffbot_tests" type="check_amcl_bag.py" time-limit="150.0">
    <param name="bag" value="$(find diffbot_tests)/bags/amcl_lobby_kinect.bag"/>
    <param name="rate" value="2.0"/>
    <rosparam param="windows">[[10.0, 40.0, 0.3, 0.2], [40.0, 131.0, 0.15, 0.1]]</rosparam>
  </test>
</launch>
