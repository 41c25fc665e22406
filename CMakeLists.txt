# Workspace top level: configures every catkin package below this folder as one CMake project
# (what catkin's toplevel.cmake does), for IDEs and plain CMake users:
#
#   mkdir /tmp/ws-build && cd /tmp/ws-build && cmake /path/to/checkout && make -j2
#
# The documented build is colcon (scripts/build.sh, which passes --base-paths src so colcon does not
# take this file for a package of its own). Hidden folders (.venv) and colcon's build/ install/ log/
# (they carry COLCON_IGNORE) are not crawled for packages.
cmake_minimum_required(VERSION 3.16)
project(bim_localization_workspace)

set(CATKIN_TOPLEVEL TRUE)
# Debian's catkin and pluginlib need the system interpreter, not a pyenv one found first on PATH.
if(NOT DEFINED PYTHON_EXECUTABLE)
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python used by catkin")
endif()
if(NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python used by pluginlib")
endif()

set(CATKIN_TOPLEVEL_FIND_PACKAGE TRUE)
find_package(catkin REQUIRED)
unset(CATKIN_TOPLEVEL_FIND_PACKAGE)

catkin_workspace()
