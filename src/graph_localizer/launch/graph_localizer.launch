<!-- The graph localizer on a pose-graph map.

     roslaunch graph_localizer graph_localizer.launch pbstream:=MAP.pbstream [initial_pose_x:= initial_pose_y:= initial_pose_a:=]
               [scan:=/scan] [use_sim_time:=true]
     Without an initial pose it localizes globally (unless wait_for_handoff:=true: then it waits for GMCL).
     storeys:=MODEL.storeys.yaml instead of pbstream: each storey's <map stem>.pbstream, switched with the map server.
-->
<launch>
  <arg name="pbstream" default=""/>            <!-- the pose-graph map, or: -->
  <arg name="storeys" default=""/>             <!-- an ifc2ogm storey index: follow the map server's storey topic -->
  <arg name="initial_pose_x" default=""/>
  <arg name="initial_pose_y" default=""/>
  <arg name="initial_pose_a" default="0.0"/>
  <arg name="scan" default="/scan"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="manager" default=""/>              <!-- load into this running nodelet manager; empty: start one -->
  <arg name="wait_for_handoff" default="false"/>
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="config" default="$(find graph_localizer)/config/graph_localizer.yaml"/>
  <arg name="rviz" default="false"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <arg name="_manager" value="$(eval arg('manager') if arg('manager') else 'graph_localizer_manager')"/>
  <node unless="$(eval bool(arg('manager')))" pkg="nodelet" type="nodelet" name="graph_localizer_manager"
        args="manager" output="screen"/>

  <node pkg="nodelet" type="nodelet" name="graph_localizer" output="screen"
        args="load graph_localizer/GraphLocalizerNodelet $(arg _manager)">
    <rosparam file="$(arg config)" command="load"/>
    <param name="pbstream" value="$(arg pbstream)"/>
    <param name="storeys" value="$(arg storeys)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="wait_for_handoff" value="$(arg wait_for_handoff)"/>
    <param if="$(eval arg('initial_pose_x') != '' and arg('initial_pose_y') != '')" name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <param if="$(eval arg('initial_pose_x') != '' and arg('initial_pose_y') != '')" name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <param if="$(eval arg('initial_pose_x') != '' and arg('initial_pose_y') != '')" name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find graph_localizer)/rviz/graph_localizer.rviz"/>
</launch>
