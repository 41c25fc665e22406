<?xml version="1.0"?>
<package format="3">
  <name>gmcl_handoff</name>
  <version>0.1.0</version>
  <description>
    GMCL global localization on MRPT 2.5 (similar energy regions, optimal and intelligent filters on top of
    MRPT's KLD particle filter, likelihood field and odometry motion models) as a ROS-free core library and a
    thin nodelet, with a live hand-off to the graph localizer (graph_localizer/LocalizationStatus protocol).
  </description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>bim_map_server</depend>
  <depend>ogm2pgbm</depend>
  <depend>graph_localizer</depend>
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>std_srvs</depend>
  <test_depend>rosgraph_msgs</test_depend>
  <depend>rosbag</depend>
  <depend>libmrpt-maps-dev</depend>
  <depend>libmrpt-slam-dev</depend>
  <depend>libmrpt-ros1bridge-dev</depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
