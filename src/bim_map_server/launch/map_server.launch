<!-- Serves a map_server map or an ifc2ogm storey set as latched /map, /map_metadata, static_map,
     with storey switching (switch_storey) and room labels (/room_labels).

     roslaunch bim_map_server map_server.launch map:=/path/map.yaml
     roslaunch bim_map_server map_server.launch storeys:=/path/model.storeys.yaml storey:=Erdgeschoss rviz:=true
-->
<launch>
  <arg name="map" default=""/>            <!-- a map_server yaml -->
  <arg name="storeys" default=""/>        <!-- or an ifc2ogm <model>.storeys.yaml -->
  <arg name="storey" default=""/>         <!-- initial storey (name or id); default: elevation closest to 0 -->
  <arg name="frame_id" default="map"/>
  <arg name="manager" default=""/>        <!-- load into this running nodelet manager; empty: start one -->
  <arg name="rviz" default="false"/>
  <arg name="use_sim_time" default="false"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <arg name="_manager" value="$(eval arg('manager') if arg('manager') else 'map_server_manager')"/>
  <node unless="$(eval bool(arg('manager')))" pkg="nodelet" type="nodelet" name="map_server_manager"
        args="manager" output="screen"/>

  <node pkg="nodelet" type="nodelet" name="map_server" args="load bim_map_server/MapServerNodelet $(arg _manager)"
        output="screen">
    <param name="map" value="$(arg map)"/>
    <param name="storeys" value="$(arg storeys)"/>
    <param name="storey" value="$(arg storey)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find bim_map_server)/rviz/map_server.rviz"/>
</launch>
