<?xml version="1.0"?>
<!-- A test double of a localizer for the scenario bench's own tests (bench/tests): found through
     ROS_PACKAGE_PATH only; bench/COLCON_IGNORE keeps colcon and the catkin workspace from building it. -->
<package format="2">
  <name>bench_fake_localizer</name>
  <version>0.1.0</version>
  <description>Republishes /ground_truth with a known offset as a localizer estimate (bench tests only).</description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
</package>
