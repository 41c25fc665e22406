cmake_minimum_required(VERSION 3.16)
project(gmcl_handoff)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/devel/lib/python3/dist-packages)

find_package(catkin REQUIRED COMPONENTS bim_map_server ogm2pgbm graph_localizer roscpp nodelet pluginlib tf2
  tf2_ros tf2_geometry_msgs tf2_msgs nav_msgs sensor_msgs geometry_msgs visualization_msgs std_srvs rosbag)
find_package(MRPT 2.5 REQUIRED COMPONENTS maps slam ros1bridge)
find_package(yaml-cpp REQUIRED)  # gmcl_replay --params
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)  # the beam model's distance field; ogm2pgbm's planner types (simulation)

# The neighbours' catkin variables also carry their ROS dependencies; the core takes only their ROS-free
# libraries (bim_map_server_core: the map type; ogm2pgbm_core: the ray caster, planner, odometry model).
set(NEIGHBOUR_CORE_LIBRARIES "")
foreach(lib ${bim_map_server_LIBRARIES} ${ogm2pgbm_LIBRARIES})
  if(lib MATCHES "(bim_map_server_core|ogm2pgbm_core)")
    list(APPEND NEIGHBOUR_CORE_LIBRARIES ${lib})
  endif()
  if(lib MATCHES "ogm2pgbm_ros")
    set(OGM2PGBM_ROS_LIBRARY ${lib})
  endif()
  if(lib MATCHES "bim_map_server_ros")  # fromOccupancyGridMsg (ros_conversions.h)
    set(BIM_MAP_SERVER_ROS_LIBRARY ${lib})
  endif()
endforeach()
list(REMOVE_DUPLICATES NEIGHBOUR_CORE_LIBRARIES)
if(NOT NEIGHBOUR_CORE_LIBRARIES MATCHES "ogm2pgbm_core" OR NOT NEIGHBOUR_CORE_LIBRARIES MATCHES "bim_map_server_core")
  message(FATAL_ERROR "need bim_map_server_core and ogm2pgbm_core (got: ${NEIGHBOUR_CORE_LIBRARIES})")
endif()
if(NOT BIM_MAP_SERVER_ROS_LIBRARY OR NOT OGM2PGBM_ROS_LIBRARY)
  message(FATAL_ERROR "need bim_map_server_ros and ogm2pgbm_ros (got: ${bim_map_server_LIBRARIES} ${ogm2pgbm_LIBRARIES})")
endif()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES gmcl_handoff_core
  CATKIN_DEPENDS bim_map_server ogm2pgbm graph_localizer roscpp nodelet tf2_ros nav_msgs sensor_msgs geometry_msgs
)

# ROS-free core: the filter (on MRPT), the energy map, the hand-off monitor.
add_library(gmcl_handoff_core
  src/config_reader.cpp
  src/range_scan.cpp
  src/beam_caster.cpp
  src/energy_map.cpp
  src/random_injection.cpp
  src/intelligent_filter.cpp
  src/gmcl_filter.cpp
  src/handoff_monitor.cpp
  src/place_tracker.cpp
)
target_include_directories(gmcl_handoff_core PUBLIC include ${bim_map_server_INCLUDE_DIRS} ${ogm2pgbm_INCLUDE_DIRS})
target_link_libraries(gmcl_handoff_core PUBLIC mrpt::maps mrpt::slam ${NEIGHBOUR_CORE_LIBRARIES} ${OpenCV_LIBS})
set_target_properties(gmcl_handoff_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Synthetic runs (tests, benchmark, test bags); ROS-free, not exported.
add_library(gmcl_handoff_sim STATIC src/simulation.cpp)
target_link_libraries(gmcl_handoff_sim PUBLIC gmcl_handoff_core ${OpenCV_LIBS})
set_target_properties(gmcl_handoff_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The nodelet: parameters, message conversion, publishing.
add_library(gmcl_handoff_nodelet src/gmcl_nodelet.cpp src/ros_parameters.cpp)
target_include_directories(gmcl_handoff_nodelet PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(gmcl_handoff_nodelet gmcl_handoff_core mrpt::ros1bridge ${BIM_MAP_SERVER_ROS_LIBRARY} ${catkin_LIBRARIES})
add_dependencies(gmcl_handoff_nodelet ${catkin_EXPORTED_TARGETS})

# Benchmark: energy map build, CPU per update, global-localization success (prints tables).
add_executable(gmcl_benchmark src/tools/gmcl_benchmark.cpp)
target_link_libraries(gmcl_benchmark gmcl_handoff_sim)
target_compile_definitions(gmcl_benchmark PRIVATE GMCL_SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data")

# Offline replay of a bag through the filter core against its ground truth (tracking RMSE, global
# localization over many seeds).
add_executable(gmcl_replay src/tools/gmcl_replay.cpp)
target_include_directories(gmcl_replay PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(gmcl_replay gmcl_handoff_core ${catkin_LIBRARIES} yaml-cpp)

install(TARGETS gmcl_benchmark gmcl_replay RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS gmcl_handoff_core gmcl_handoff_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION}
  PATTERN "simulation.h" EXCLUDE PATTERN "ros_parameters.h" EXCLUDE)
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  set(GMCL_TEST_DEFINITIONS SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data"
    WORKSPACE_MAPS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../maps" TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data")
  catkin_add_gtest(test_gmcl_core
    test/test_range_scan.cpp
    test/test_energy_map.cpp
    test/test_intelligent_filter.cpp
    test/test_random_injection.cpp
    test/test_handoff_monitor.cpp
    test/test_place_tracker.cpp
    test/test_beam_caster.cpp
    test/test_config_reader.cpp)
  target_link_libraries(test_gmcl_core gmcl_handoff_sim gtest_main)
  target_compile_definitions(test_gmcl_core PRIVATE ${GMCL_TEST_DEFINITIONS})

  catkin_add_gtest(test_gmcl_filter test/test_gmcl_filter.cpp)
  target_link_libraries(test_gmcl_filter gmcl_handoff_sim gtest_main)
  target_compile_definitions(test_gmcl_filter PRIVATE ${GMCL_TEST_DEFINITIONS})

  # Global localization on a mirror-symmetric floor: no hand-off before the scans tell the wings apart.
  catkin_add_gtest(test_gmcl_mirror test/test_mirror_floor.cpp)
  target_link_libraries(test_gmcl_mirror gmcl_handoff_sim gtest_main)

  # rostests: simulated bench runs (the bag is written by the test) with a fake graph localizer.
  find_package(rostest REQUIRED)
  add_executable(make_scenario_bag test/make_scenario_bag.cpp)
  target_link_libraries(make_scenario_bag gmcl_handoff_sim ${OGM2PGBM_ROS_LIBRARY} ${catkin_LIBRARIES})
  set(SHARED_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data)
  set(MAKE_SCENARIO_BAG ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/make_scenario_bag)
  # The Python test nodes, where roslaunch finds a package's executables (devel space).
  foreach(script fake_graph_localizer.py test_scenario.py test_bad_input.py test_looping_bag.py system_common.py system_localization_test.py
    system_rviz_test.py system_storeys_test.py system_faults_test.py system_soak.py system_soak_test.py)
    configure_file(test/${script} ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/${script} COPYONLY)
  endforeach()
  get_filename_component(WORKSPACE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  configure_file(test/scenario.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/scenario.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/scenario.test ARGS scenario:=1)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/scenario.test ARGS scenario:=2)
  add_rostest(test/bad_input.test)
  configure_file(test/looping_bag.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/looping_bag.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/looping_bag.test DEPENDENCIES make_scenario_bag)
  # The whole system (launch/localization.launch of the workspace) on bench runs with people: S1-2 in the BIM
  # world, S2-2 furnished with changed walls.
  configure_file(test/system_localization.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/system_localization.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_localization.test ARGS scenario:=S1-2)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_localization.test ARGS scenario:=S2-2)
  # rviz with launch/localization.rviz on a bench bag under Xvfb; screenshots in test_artifacts/.
  configure_file(test/system_rviz.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/system_rviz.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_rviz.test)
  # Storey switching of launch/localization.launch on maps from scripts/build_maps.sh.
  configure_file(test/system_storeys.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/system_storeys.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_storeys.test)
  # Faults during one run (scans stop, odometry tf missing, kidnapping, map server and graph localizer restarted):
  # the system recovers by itself within bounds; the times to recover are printed.
  configure_file(test/system_faults.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/system_faults.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_faults.test)
  # A 5-minute soak (memory slope, error and CPU per scan per window); the hour-long one is scripts/soak.sh.
  configure_file(test/system_soak.test.in ${CMAKE_CURRENT_BINARY_DIR}/test/system_soak.test @ONLY)
  add_rostest(${CMAKE_CURRENT_BINARY_DIR}/test/system_soak.test)
endif()
