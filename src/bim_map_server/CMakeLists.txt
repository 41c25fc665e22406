cmake_minimum_required(VERSION 3.16)
project(bim_map_server)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)

# Python tools (ifc2ogm) run on the venv made by scripts/setup.sh; rostest's Python side needs this dir early.
set(BIM_TOOLS_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python interpreter with IfcOpenShell for ifc2ogm")
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/devel/lib/python3/dist-packages)

find_package(catkin REQUIRED COMPONENTS roscpp nodelet pluginlib nav_msgs std_msgs geometry_msgs
  visualization_msgs message_generation)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)

catkin_python_setup()
add_message_files(FILES StoreyList.msg)
add_service_files(FILES SwitchStorey.srv)
generate_messages(DEPENDENCIES std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES bim_map_server_core bim_map_server_ros
  CATKIN_DEPENDS roscpp nav_msgs std_msgs visualization_msgs message_runtime
  DEPENDS OpenCV
)

# ROS-free core: map_server map I/O, storey sets, semantic sidecars, parameter sources.
add_library(bim_map_server_core src/occupancy_map.cpp src/map_io.cpp src/image_header.cpp src/storey_set.cpp
  src/parameter_source.cpp)
target_include_directories(bim_map_server_core PUBLIC include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(bim_map_server_core PUBLIC ${OpenCV_LIBS} yaml-cpp PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(bim_map_server_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ROS message conversions (OccupancyGrid, room markers), shared with the localizers' nodelets.
add_library(bim_map_server_ros src/ros_conversions.cpp)
target_include_directories(bim_map_server_ros PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(bim_map_server_ros PUBLIC bim_map_server_core ${catkin_LIBRARIES})

# The nodelet.
add_library(bim_map_server_nodelet src/map_server_nodelet.cpp)
target_include_directories(bim_map_server_nodelet PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(bim_map_server_nodelet bim_map_server_ros ${catkin_LIBRARIES})
add_dependencies(bim_map_server_nodelet ${PROJECT_NAME}_generate_messages_cpp)

# ifc2ogm: the launcher is configured with the tools' interpreter and the module's source folder.
set(BIM_PYTHON_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/src)
configure_file(scripts/ifc2ogm.in ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/ifc2ogm @ONLY)
configure_file(scripts/ifc2ogm.in ${CMAKE_CURRENT_BINARY_DIR}/ifc2ogm @ONLY)
install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/ifc2ogm DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(PROGRAMS scripts/benchmark_ifc2ogm.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS bim_map_server_core bim_map_server_ros bim_map_server_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_add_gtest(test_map_io test/test_map_io.cpp test/test_storey_set.cpp)
  target_link_libraries(test_map_io bim_map_server_core gtest_main)
  target_compile_definitions(test_map_io PRIVATE SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data")

  add_rostest_gtest(test_map_server_nodelet test/map_server_nodelet.test test/test_map_server_nodelet.cpp)
  target_link_libraries(test_map_server_nodelet bim_map_server_ros ${catkin_LIBRARIES})
  add_dependencies(test_map_server_nodelet ${PROJECT_NAME}_generate_messages_cpp)

  # ifc2ogm's pytest suite, run with the tools' interpreter; results land beside the gtest results.
  catkin_run_tests_target("pytest" "ifc2ogm" "pytest-ifc2ogm.xml"
    COMMAND "${BIM_TOOLS_PYTHON} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/test/python --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-ifc2ogm.xml"
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
endif()
