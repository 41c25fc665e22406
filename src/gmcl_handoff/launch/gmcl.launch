<!-- GMCL global localization with the live hand-off, as nodelets: the map server and GMCL in one manager.

     roslaunch gmcl_handoff gmcl.launch map:=MAP.yaml [global:=true] [initial_pose_x:= initial_pose_y:= initial_pose_a:=]
               [scan:=/scan] [use_sim_time:=true] [manager:=NAME] [use_ser:= use_optimal:= use_intelligent:=]
               [handoff:=true|false] [odom_model_type:=diff|omni] [params:=EXTRA.yaml] [rviz:=true]

     Without global:=true and without any initial_pose_*, GMCL starts with a global localization (spread over
     the similar energy regions of the first scan); with an initial pose it starts around it, as AMCL does.
     use_ser:=false use_optimal:=false use_intelligent:=false is the AMCL-like baseline.
-->
<launch>
  <arg name="map" default=""/>              <!-- map_server yaml for bim_map_server; empty: use a running map server -->
  <arg name="global" default="false"/>
  <arg name="initial_pose_x" default=""/>
  <arg name="initial_pose_y" default=""/>
  <arg name="initial_pose_a" default=""/>
  <arg name="scan" default="scan"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="manager" default=""/>          <!-- load into this running nodelet manager; empty: start one -->
  <arg name="use_ser" default="true"/>
  <arg name="use_optimal" default="true"/>
  <arg name="use_intelligent" default="true"/>
  <arg name="handoff" default="true"/>
  <arg name="global_frame_id" default="map"/>
  <arg name="odom_frame_id" default="odom"/>
  <arg name="base_frame_id" default="base_link"/>
  <arg name="odom_model_type" default="diff"/>
  <arg name="seed" default="0"/>            <!-- 0: random -->
  <arg name="params" default=""/>           <!-- optional yaml of further GMCL parameters (README table) -->
  <arg name="output" default="screen"/>
  <arg name="rviz" default="false"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <arg name="_manager" value="$(eval arg('manager') if arg('manager') else 'gmcl_manager')"/>
  <node unless="$(eval bool(arg('manager')))" pkg="nodelet" type="nodelet" name="gmcl_manager" args="manager"
        output="$(arg output)"/>

  <node if="$(eval arg('map') != '')" pkg="nodelet" type="nodelet" name="map_server"
        args="load bim_map_server/MapServerNodelet $(arg _manager)" output="$(arg output)">
    <param name="map" value="$(arg map)"/>
    <param name="frame_id" value="$(arg global_frame_id)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="gmcl" args="load gmcl_handoff/GmclNodelet $(arg _manager)"
        output="$(arg output)">
    <remap from="scan" to="$(arg scan)"/>
    <rosparam if="$(eval arg('params') != '')" command="load" file="$(arg params)"/>
    <param name="global_localization_at_start" value="$(arg global)"/>
    <param if="$(eval arg('initial_pose_x') != '')" name="initial_pose_x" value="$(arg initial_pose_x)" type="double"/>
    <param if="$(eval arg('initial_pose_y') != '')" name="initial_pose_y" value="$(arg initial_pose_y)" type="double"/>
    <param if="$(eval arg('initial_pose_a') != '')" name="initial_pose_a" value="$(arg initial_pose_a)" type="double"/>
    <param name="use_ser" value="$(arg use_ser)"/>
    <param name="use_optimal" value="$(arg use_optimal)"/>
    <param name="use_intelligent" value="$(arg use_intelligent)"/>
    <param name="handoff" value="$(arg handoff)"/>
    <param name="global_frame_id" value="$(arg global_frame_id)"/>
    <param name="odom_frame_id" value="$(arg odom_frame_id)"/>
    <param name="base_frame_id" value="$(arg base_frame_id)"/>
    <param name="odom_model_type" value="$(arg odom_model_type)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find gmcl_handoff)/rviz/gmcl.rviz"/>
</launch>
