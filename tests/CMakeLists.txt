cmake_minimum_required(VERSION 3.0.2)
project(diffbot_tests)

find_package(catkin REQUIRED)
catkin_package()

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # every *.test here is one end-to-end rostest suite
  file(GLOB ROSTESTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*.test)
  foreach(t ${ROSTESTS})
    add_rostest(${t})
  endforeach()
endif()
