cmake_minimum_required(VERSION 3.16)
project(graph_localizer)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/devel/lib/python3/dist-packages)

find_package(catkin REQUIRED COMPONENTS roscpp nodelet pluginlib tf2 tf2_ros tf2_geometry_msgs std_msgs
  geometry_msgs sensor_msgs nav_msgs visualization_msgs std_srvs message_generation ogm2pgbm bim_map_server)
find_package(Ceres 2.1 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
find_package(Eigen3 REQUIRED)

add_message_files(FILES LocalizationStatus.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES graph_localizer_core
  CATKIN_DEPENDS std_msgs geometry_msgs message_runtime ogm2pgbm bim_map_server
)

# ogm2pgbm's catkin variables carry its ROS front ends too; the core takes only the ROS-free libraries.
set(GL_CORE_DEPS "")
foreach(lib ${ogm2pgbm_LIBRARIES} ${bim_map_server_LIBRARIES})
  if(lib MATCHES "ogm2pgbm_core|bim_map_server_core")
    list(APPEND GL_CORE_DEPS ${lib})
  endif()
endforeach()

# ROS-free core: matching grids, Ceres and branch-and-bound matchers, sliding window, the localizer pipeline.
add_library(graph_localizer_core
  src/matching_grid.cpp
  src/frozen_map.cpp
  src/ceres_scan_matcher.cpp
  src/fast_correlative_scan_matcher.cpp
  src/scan_preprocessor.cpp
  src/scan_lines.cpp
  src/scan_to_scan_matcher.cpp
  src/sliding_window.cpp
  src/local_submap.cpp
  src/graph_localizer.cpp
  src/transform_smoother.cpp
  src/config_reader.cpp
)
target_include_directories(graph_localizer_core PUBLIC include ${ogm2pgbm_INCLUDE_DIRS} ${bim_map_server_INCLUDE_DIRS}
  ${EIGEN3_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(graph_localizer_core PUBLIC ${GL_CORE_DEPS} Ceres::ceres ${PCL_LIBRARIES} ${OpenCV_LIBS})
target_compile_definitions(graph_localizer_core PUBLIC ${PCL_DEFINITIONS})
set_target_properties(graph_localizer_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The nodelet: ROS messages, tf, parameters, markers around the core.
add_library(graph_localizer_nodelet src/graph_localizer_nodelet.cpp src/visualization.cpp)
target_include_directories(graph_localizer_nodelet PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(graph_localizer_nodelet graph_localizer_core ${catkin_LIBRARIES})
add_dependencies(graph_localizer_nodelet ${PROJECT_NAME}_generate_messages_cpp)

# What the operator watches (the rviz panel's model): status reports in, rows out. ROS-free, Qt-free.
add_library(graph_localizer_monitor src/localization_monitor.cpp)
target_include_directories(graph_localizer_monitor PUBLIC include)
set_target_properties(graph_localizer_monitor PROPERTIES POSITION_INDEPENDENT_CODE ON)

# rviz plugins (rviz_plugins.xml): the localization panel and the 3D view's status text and uncertainty.
# rviz is not a catkin component above: the nodelets must not link it.
find_package(rviz REQUIRED)
find_package(Qt5 REQUIRED COMPONENTS Widgets)
add_library(graph_localizer_rviz
  src/rviz/localization_panel.h src/rviz/localization_panel.cpp
  src/rviz/localization_display.h src/rviz/localization_display.cpp)
set_target_properties(graph_localizer_rviz PROPERTIES AUTOMOC ON)
target_include_directories(graph_localizer_rviz PRIVATE ${catkin_INCLUDE_DIRS})
# Ogre's headers are not -Wextra clean.
target_include_directories(graph_localizer_rviz SYSTEM PRIVATE ${rviz_INCLUDE_DIRS} /usr/include/OGRE)
target_link_libraries(graph_localizer_rviz graph_localizer_monitor ${rviz_LIBRARIES} ${catkin_LIBRARIES} Qt5::Widgets)
target_compile_definitions(graph_localizer_rviz PRIVATE QT_NO_KEYWORDS)
add_dependencies(graph_localizer_rviz ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

# Offline replay of a bag through the core against its ground truth (accuracy, per-scan processing time).
add_executable(graph_localizer_replay src/tools/graph_localizer_replay.cpp)
target_include_directories(graph_localizer_replay PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(graph_localizer_replay graph_localizer_core ${catkin_LIBRARIES})

install(TARGETS graph_localizer_core graph_localizer_nodelet graph_localizer_monitor graph_localizer_rviz
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS graph_localizer_replay RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES nodelet_plugins.xml rviz_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch config rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  set(GL_TEST_DEFINITIONS SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data")
  catkin_add_gtest(test_graph_localizer_core test/test_matchers.cpp test/test_localizer.cpp test/test_transform_smoother.cpp)
  target_link_libraries(test_graph_localizer_core graph_localizer_core gtest_main)
  target_compile_definitions(test_graph_localizer_core PRIVATE ${GL_TEST_DEFINITIONS})
  catkin_add_gtest(test_localization_monitor test/test_localization_monitor.cpp)
  target_link_libraries(test_localization_monitor graph_localizer_monitor gtest_main)

  find_package(rostest REQUIRED)
  add_rostest_gtest(test_graph_localizer_node test/graph_localizer_node.test test/test_graph_localizer_node.cpp)
  target_link_libraries(test_graph_localizer_node graph_localizer_core ${catkin_LIBRARIES})
  target_include_directories(test_graph_localizer_node PRIVATE ${catkin_INCLUDE_DIRS})
  # simulate_run is ogm2pgbm's installed tool; found through the catkin prefix of ogm2pgbm.
  find_program(SIMULATE_RUN_EXE simulate_run PATHS ${ogm2pgbm_PREFIX}/lib/ogm2pgbm ${ogm2pgbm_DIR}/../../../lib/ogm2pgbm NO_DEFAULT_PATH)
  target_compile_definitions(test_graph_localizer_node PRIVATE ${GL_TEST_DEFINITIONS} SIMULATE_RUN="${SIMULATE_RUN_EXE}"
    GRAPH_LOCALIZER_REPLAY="$<TARGET_FILE:graph_localizer_replay>")
  add_dependencies(test_graph_localizer_node graph_localizer_nodelet graph_localizer_replay ${PROJECT_NAME}_generate_messages_cpp)
endif()
