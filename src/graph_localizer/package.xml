<?xml version="1.0"?>
<package format="3">
  <name>graph_localizer</name>
  <version>0.1.0</version>
  <description>
    Ceres submap-matching graph localizer on a frozen pose-graph map (.pbstream): local scan matching,
    constraints to the frozen submaps, sliding-window pose-graph optimization, publishing map -> odom.
    Also owns the LocalizationStatus message of the GMCL hand-off protocol and the rviz panel and display that
    show both localizers' status.
  </description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>ogm2pgbm</depend>
  <depend>bim_map_server</depend>
  <depend>libceres-dev</depend>
  <depend>libpcl-all-dev</depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <depend>rviz</depend>
  <build_depend>qtbase5-dev</build_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <rviz plugin="${prefix}/rviz_plugins.xml"/>
  </export>
</package>
