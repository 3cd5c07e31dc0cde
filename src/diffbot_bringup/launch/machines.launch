<!-- The two machines of the thesis's robot (thesis §3.4): the Raspberry Pi on the robot runs
     serial_node, base_controller, the Kinect path (kinect_freenect -> depthimage_to_laserscan,
     robot_state_publisher) and the safety layer next to the base; the laptop runs slam_gmapping,
     map_server, amcl, move_base and RViz. Every launch file of diffbot_bringup includes this file
     and tags its nodes machine="robot" or machine="laptop".

     By default both are localhost: everything runs where roslaunch runs (one computer, or the
     simulator). To split the nodes, run roslaunch on the laptop with
         export DIFFBOT_ROBOT_HOST=<pi address>  DIFFBOT_ROBOT_USER=<login on the pi>
     (and DIFFBOT_LAPTOP_HOST if roslaunch runs elsewhere); roslaunch then starts the robot's
     nodes over ssh through scripts/env_loader.sh of the same workspace path on the Pi
     (DIFFBOT_ROBOT_ENV_LOADER overrides it). ROS_MASTER_URI / ROS_IP: docs/hardware.md. -->
<launch>
  <machine name="robot" address="$(optenv DIFFBOT_ROBOT_HOST localhost)"
           user="$(optenv DIFFBOT_ROBOT_USER)"
           env-loader="$(eval optenv('DIFFBOT_ROBOT_ENV_LOADER', find('diffbot_bringup') + '/scripts/env_loader.sh'))" timeout="20"/>
  <machine name="laptop" address="$(optenv DIFFBOT_LAPTOP_HOST localhost)"
           user="$(optenv DIFFBOT_LAPTOP_USER)"
           env-loader="$(eval optenv('DIFFBOT_LAPTOP_ENV_LOADER', find('diffbot_bringup') + '/scripts/env_loader.sh'))" timeout="20"/>
</launch>
