cmake_minimum_required(VERSION 3.0.2)
project(diffbot_bringup)

find_package(catkin REQUIRED)
catkin_package()

install(DIRECTORY launch config urdf rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(PROGRAMS scripts/env_loader.sh DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/scripts)
