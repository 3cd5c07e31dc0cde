cmake_minimum_required(VERSION 3.0.2)
project(diffbot_base)

find_package(catkin REQUIRED)
catkin_python_setup()
catkin_package()

# every file in nodes/ is a ROS node entry point (import + main())
file(GLOB NODE_PROGRAMS LIST_DIRECTORIES false CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)
catkin_install_python(PROGRAMS ${NODE_PROGRAMS} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # every test/*.test is one rostest suite
  file(GLOB ROSTESTS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/test/*.test)
  foreach(t ${ROSTESTS})
    add_rostest(${t})
  endforeach()
endif()
