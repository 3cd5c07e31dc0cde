cmake_minimum_required(VERSION 3.0.2)
project(diffbot_tests)

find_package(catkin REQUIRED)
catkin_package()

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(odometry_demo.test)
endif()
