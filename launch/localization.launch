<!-- The whole localization system in ONE nodelet manager: the BIM map server, GMCL (global localization,
     recovery) and the graph localizer (tracking on the pose-graph map), with the live hand-off between them.
     Scans come in once (one subscription in the manager process, shared by both localizers).

     One storey:        roslaunch launch/localization.launch map:=MAP.yaml pbstream:=MAP.pbstream
     A storey set:      roslaunch launch/localization.launch storeys:=maps/AC20-FZK-Haus/AC20-FZK-Haus.storeys.yaml [storey:=Erdgeschoss]
                        (each storey's pose-graph map is <map stem>.pbstream beside its map yaml, as
                        scripts/build_maps.sh writes them; `rosservice call /switch_storey Dachgeschoss` switches
                        the map server, GMCL and the graph localizer together)
     Options:           initial_pose_x:= initial_pose_y:= initial_pose_a:=   (AMCL names; default: global localization)
                        scan:=/scan  map_frame:= odom_frame:= base_frame:=  laser_frame:= laser_pose:="x y z yaw pitch roll"
                        use_sim_time:=true  rviz:=true  gmcl_params:=EXTRA.yaml  graph_config:=GRAPH.yaml

     Inputs, as from any robot driver (remaps only): sensor_msgs/LaserScan on `scan`, tf odom_frame -> base_frame
     (odometry, REP 105) and base_frame -> the scan's frame (or laser_pose:=, published here). Output: tf
     map_frame -> odom_frame from exactly one of the two localizers at any time; gmcl_pose, graph_pose, status.
-->
<launch>
  <!-- Maps: one storey (map + pbstream) or a storey set (storeys). -->
  <arg name="map" default=""/>               <!-- a map_server yaml (ifc2ogm writes them) -->
  <arg name="pbstream" default=""/>          <!-- its pose-graph map (ogm2pgbm) -->
  <arg name="storeys" default=""/>           <!-- or: an ifc2ogm <model>.storeys.yaml -->
  <arg name="storey" default=""/>            <!-- initial storey (name or id); default: elevation closest to 0 -->

  <!-- Start: global localization unless an initial pose is given (GMCL starts around it and hands off). -->
  <arg name="initial_pose_x" default=""/>
  <arg name="initial_pose_y" default=""/>
  <arg name="initial_pose_a" default=""/>

  <!-- The robot. -->
  <arg name="scan" default="/scan"/>
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="laser_frame" default="laser"/>  <!-- used with laser_pose only; otherwise the scans' frame_id counts -->
  <arg name="laser_pose" default=""/>        <!-- "x y z yaw pitch roll" of laser_frame in base_frame, if the robot does not publish it -->
  <arg name="odom_model_type" default="diff"/>  <!-- diff | omni -->

  <arg name="use_sim_time" default="false"/>
  <arg name="manager" default="localization_manager"/>
  <arg name="num_worker_threads" default="4"/>
  <arg name="gmcl_params" default=""/>       <!-- optional yaml of further GMCL parameters -->
  <arg name="graph_config" default="$(find graph_localizer)/config/graph_localizer.yaml"/>
  <arg name="seed" default="0"/>             <!-- GMCL's random seed; 0: random -->
  <arg name="output" default="screen"/>
  <arg name="rviz" default="false"/>

  <!-- Exactly one map source; the graph localizer gets the same choice. -->
  <arg name="_single" value="$(eval arg('map') != '' and arg('pbstream') != '' and arg('storeys') == '')"/>
  <arg name="_set" value="$(eval arg('storeys') != '' and arg('map') == '' and arg('pbstream') == '')"/>
  <arg if="$(eval not arg('_single') and not arg('_set'))" name="_bad_maps"
       value="$(eval error_localization_launch_needs_map_and_pbstream_or_storeys_not_both)"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="$(arg output)">
    <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
  </node>

  <node if="$(eval arg('laser_pose') != '')" pkg="tf2_ros" type="static_transform_publisher" name="laser_mount"
        args="$(arg laser_pose) $(arg base_frame) $(arg laser_frame)"/>

  <include file="$(find bim_map_server)/launch/map_server.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="storeys" value="$(arg storeys)"/>
    <arg name="storey" value="$(arg storey)"/>
    <arg name="frame_id" value="$(arg map_frame)"/>
    <arg name="use_sim_time" value="$(arg use_sim_time)"/>
  </include>

  <!-- map:="" : GMCL takes /map from the map server above (a new storey restarts its global localization). -->
  <include file="$(find gmcl_handoff)/launch/gmcl.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="map" value=""/>
    <arg name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <arg name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <arg name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <arg name="scan" value="$(arg scan)"/>
    <arg name="use_sim_time" value="$(arg use_sim_time)"/>
    <arg name="handoff" value="true"/>
    <arg name="global_frame_id" value="$(arg map_frame)"/>
    <arg name="odom_frame_id" value="$(arg odom_frame)"/>
    <arg name="base_frame_id" value="$(arg base_frame)"/>
    <arg name="odom_model_type" value="$(arg odom_model_type)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="params" value="$(arg gmcl_params)"/>
    <arg name="output" value="$(arg output)"/>
  </include>

  <!-- The graph localizer waits for GMCL's hand-off (no initial pose of its own: one start protocol). -->
  <include file="$(find graph_localizer)/launch/graph_localizer.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="pbstream" value="$(arg pbstream)"/>
    <arg name="storeys" value="$(arg storeys)"/>
    <arg name="scan" value="$(arg scan)"/>
    <arg name="use_sim_time" value="$(arg use_sim_time)"/>
    <arg name="wait_for_handoff" value="true"/>
    <arg name="map_frame" value="$(arg map_frame)"/>
    <arg name="odom_frame" value="$(arg odom_frame)"/>
    <arg name="base_frame" value="$(arg base_frame)"/>
    <arg name="config" value="$(arg graph_config)"/>
  </include>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/localization.rviz"/>
</launch>
