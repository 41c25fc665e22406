<?xml version="1.0"?>
<package format="3">
  <name>ogm2pgbm</name>
  <version>0.1.0</version>
  <description>
    Occupancy grid map to pose-graph map (Cartographer .pbstream): a ROS-free core library with our own
    pbstream reader, writer, validator and submap renderer, and the pbstream_to_ogm / pbstream_info tools.
  </description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>bim_map_server</depend>
  <!-- roscpp and the message packages are for the ROS front ends (bag tools); the core stays ROS-free. -->
  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>protobuf</depend>
  <depend>zlib</depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <build_depend>protobuf-dev</build_depend>
  <depend>libembree-dev</depend>

  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
</package>
