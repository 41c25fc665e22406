cmake_minimum_required(VERSION 3.16)
project(ogm2pgbm)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)

# roscpp and the message packages are for the ROS front ends (bag tools); ogm2pgbm_core links none of them.
find_package(catkin REQUIRED COMPONENTS bim_map_server roscpp rosbag sensor_msgs nav_msgs geometry_msgs tf2_msgs)
find_package(Protobuf REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Threads REQUIRED)
find_package(embree 3 REQUIRED)  # the 3D worlds' ray casting (Debian: libembree-dev)

# bim_map_server's catkin variables also carry its ROS dependencies; the core takes only its ROS-free library.
set(BIM_MAP_SERVER_CORE_LIBRARY "")
foreach(lib ${bim_map_server_LIBRARIES})
  if(lib MATCHES "bim_map_server_core")
    list(APPEND BIM_MAP_SERVER_CORE_LIBRARY ${lib})
  endif()
endforeach()
if(NOT BIM_MAP_SERVER_CORE_LIBRARY)
  message(FATAL_ERROR "bim_map_server does not export bim_map_server_core (got: ${bim_map_server_LIBRARIES})")
endif()

# Protobuf types stay private to the core's .cpp files: the public headers only use pose_graph_map.h,
# so dependents (graph_localizer) need neither the generated headers nor protobuf's.
protobuf_generate_cpp(PBSTREAM_PROTO_SRCS PBSTREAM_PROTO_HDRS proto/pbstream.proto)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ogm2pgbm_core ogm2pgbm_ros
  CATKIN_DEPENDS bim_map_server roscpp rosbag sensor_msgs nav_msgs geometry_msgs tf2_msgs
  DEPENDS EIGEN3 OpenCV
)

# The ROS-free core. The map pipeline (free space, skeleton, coverage planner, ray caster, submap builder)
# appends its sources here.
set(OGM2PGBM_CORE_SOURCES
  src/free_space_mask.cpp
  src/skeleton.cpp
  src/coverage_planner.cpp
  src/waypoints.cpp
  src/ray_caster.cpp
  src/motion.cpp
  src/submap_builder.cpp
  src/pipeline.cpp
  src/preview.cpp
  src/pose_graph_map.cpp
  src/point_cloud_compression.cpp
  src/pbstream_writer.cpp
  src/pbstream_reader.cpp
  src/pbstream_validator.cpp
  src/submap_renderer.cpp
  src/run_simulator.cpp
  src/mesh_world.cpp
)
add_library(ogm2pgbm_core ${OGM2PGBM_CORE_SOURCES} ${PBSTREAM_PROTO_SRCS} ${PBSTREAM_PROTO_HDRS})
target_include_directories(ogm2pgbm_core
  PUBLIC include ${bim_map_server_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIRS}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(ogm2pgbm_core
  PUBLIC ${BIM_MAP_SERVER_CORE_LIBRARY} ${OpenCV_LIBS} Threads::Threads
  PRIVATE protobuf::libprotobuf ZLIB::ZLIB embree)
set_target_properties(ogm2pgbm_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The ROS side: simulated sensor data as rosbags (the map builder's --bag, the bench's robot runs) and
# robot runs read back from bags (the replay tools).
add_library(ogm2pgbm_ros src/bag_writer.cpp src/bag_reader.cpp)
target_include_directories(ogm2pgbm_ros PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(ogm2pgbm_ros PUBLIC ogm2pgbm_core ${catkin_LIBRARIES})

add_executable(ogm2pgbm src/tools/ogm2pgbm_main.cpp)
target_link_libraries(ogm2pgbm ogm2pgbm_core ogm2pgbm_ros)

# The scenario bench's robot-run simulator: writes bags, so it links the ROS side.
add_executable(simulate_run src/tools/simulate_run.cpp)
target_link_libraries(simulate_run ogm2pgbm_core ogm2pgbm_ros)

# Command-line tools: thin front ends of the core (no ROS needed; run them with rosrun).
add_executable(pbstream_to_ogm src/tools/pbstream_to_ogm.cpp)
target_link_libraries(pbstream_to_ogm ogm2pgbm_core)
add_executable(pbstream_info src/tools/pbstream_info.cpp)
target_link_libraries(pbstream_info ogm2pgbm_core)

install(TARGETS ogm2pgbm_core ogm2pgbm_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS ogm2pgbm pbstream_to_ogm pbstream_info simulate_run
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  set(OGM2PGBM_TEST_DEFINITIONS SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../../shared/data")

  catkin_add_gtest(test_map_pipeline_stages test/test_ray_caster.cpp test/test_map_stages.cpp test/test_submap_builder.cpp)
  target_link_libraries(test_map_pipeline_stages ogm2pgbm_core gtest_main)

  catkin_add_gtest(test_round_trip test/test_round_trip.cpp)
  target_link_libraries(test_round_trip ogm2pgbm_core gtest_main)
  target_compile_definitions(test_round_trip PRIVATE ${OGM2PGBM_TEST_DEFINITIONS}
    MAPS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../maps")

  find_package(rostest REQUIRED)
  add_rostest_gtest(test_bag_playback test/bag_playback.test test/test_bag_playback.cpp)
  target_link_libraries(test_bag_playback ogm2pgbm_core ${catkin_LIBRARIES})
  target_include_directories(test_bag_playback PRIVATE ${catkin_INCLUDE_DIRS})
  target_compile_definitions(test_bag_playback PRIVATE ${OGM2PGBM_TEST_DEFINITIONS} OGM2PGBM_EXE="$<TARGET_FILE:ogm2pgbm>")
  add_dependencies(test_bag_playback ogm2pgbm)

  catkin_add_gtest(test_bag_reader test/test_bag_reader.cpp)
  target_link_libraries(test_bag_reader ogm2pgbm_ros gtest_main)

  catkin_add_gtest(test_point_cloud_compression test/test_point_cloud_compression.cpp)
  target_link_libraries(test_point_cloud_compression ogm2pgbm_core gtest_main)

  catkin_add_gtest(test_pbstream_io test/test_pbstream_io.cpp)
  target_link_libraries(test_pbstream_io ogm2pgbm_core ZLIB::ZLIB gtest_main)
  target_compile_definitions(test_pbstream_io PRIVATE ${OGM2PGBM_TEST_DEFINITIONS})

  catkin_add_gtest(test_pbstream_reader_errors test/test_pbstream_reader_errors.cpp)
  target_link_libraries(test_pbstream_reader_errors ogm2pgbm_core ZLIB::ZLIB gtest_main)
  target_compile_definitions(test_pbstream_reader_errors PRIVATE ${OGM2PGBM_TEST_DEFINITIONS})

  # The command-line tools on bad input (exit code, message, no partial output).
  catkin_add_gtest(test_tools_bad_input test/test_tools_bad_input.cpp)
  target_link_libraries(test_tools_bad_input ogm2pgbm_core ZLIB::ZLIB gtest_main)
  target_compile_definitions(test_tools_bad_input PRIVATE ${OGM2PGBM_TEST_DEFINITIONS}
    OGM2PGBM_EXE="$<TARGET_FILE:ogm2pgbm>" PBSTREAM_TO_OGM_EXE="$<TARGET_FILE:pbstream_to_ogm>"
    PBSTREAM_INFO_EXE="$<TARGET_FILE:pbstream_info>")
  add_dependencies(test_tools_bad_input ogm2pgbm pbstream_to_ogm pbstream_info)

  catkin_add_gtest(test_mesh_world test/test_mesh_world.cpp)
  target_link_libraries(test_mesh_world ogm2pgbm_core gtest_main)

  catkin_add_gtest(test_run_simulator test/test_run_simulator.cpp)
  target_link_libraries(test_run_simulator ogm2pgbm_core gtest_main)

  catkin_add_gtest(test_submap_renderer test/test_submap_renderer.cpp)
  target_link_libraries(test_submap_renderer ogm2pgbm_core ${OpenCV_LIBS} gtest_main)
  target_compile_definitions(test_submap_renderer PRIVATE ${OGM2PGBM_TEST_DEFINITIONS})
endif()
