<?xml version="1.0"?>
<package format="3">
  <name>graph_localizer</name>
  <version>0.1.0</version>
  <description>
    Ceres submap-matching graph localizer on a frozen pose-graph map (.pbstream): local scan matching,
    constraints to the frozen submaps, sliding-window pose-graph optimization, publishing map -> odom.
    Also owns the LocalizationStatus message of the GMCL hand-off protocol.
  </description>
  <maintainer email="dev@bim-localization.example">BIM localization team</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
