cmake_minimum_required(VERSION 3.0.2)
project(diffbot_base)

find_package(catkin REQUIRED)
catkin_python_setup()
catkin_package()

catkin_install_python(PROGRAMS
  nodes/base_controller
  nodes/scripted_rpm
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/base_controller_default.test)
  add_rostest(test/base_controller_imu.test)
  add_rostest(test/base_controller_scales.test)
endif()
