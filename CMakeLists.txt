# Top level of the diffbot catkin workspace (what catkin's toplevel.cmake does, spelt out).
# The repository root is the source space: build with `catkin_make --source .` from here, and
# catkin finds every package below it (src/diffbot_*, and tests/ as diffbot_tests).
# In a user's own workspace the packages go in its src/ and this file is not used.
cmake_minimum_required(VERSION 3.0.2)
project(Project)

set(CATKIN_TOPLEVEL TRUE)

# catkin comes from Debian (/usr) or from a workspace on CMAKE_PREFIX_PATH.
if(NOT DEFINED CMAKE_PREFIX_PATH AND NOT "$ENV{CMAKE_PREFIX_PATH}" STREQUAL "")
  string(REPLACE ":" ";" CMAKE_PREFIX_PATH "$ENV{CMAKE_PREFIX_PATH}")
endif()
set(CATKIN_TOPLEVEL_FIND_PACKAGE TRUE)
find_package(catkin QUIET NO_POLICY_SCOPE)
unset(CATKIN_TOPLEVEL_FIND_PACKAGE)
if(NOT catkin_FOUND)
  message(FATAL_ERROR "find_package(catkin) failed: install Debian's 'catkin' package (scripts/setup.sh does).")
endif()

catkin_workspace()
