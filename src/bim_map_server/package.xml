<?xml version="1.0"?>
<package format="3">
  <name>bim_map_server</name>
  <version>0.1.0</version>
  <description>
    IFC (BIM) to 2D occupancy grid maps per storey (ifc2ogm), the shared map_server map loader,
    and a map server nodelet with multi-storey switching and room labels.
  </description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>nav_msgs</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>yaml-cpp</depend>
  <depend>libopencv-dev</depend>
  <build_depend>message_generation</build_depend>
  <build_depend>nlohmann-json-dev</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
