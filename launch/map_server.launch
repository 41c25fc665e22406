<!-- The map server on its own (see src/bim_map_server/launch/map_server.launch for all arguments):
     roslaunch launch/map_server.launch storeys:=maps/AC20-FZK-Haus/AC20-FZK-Haus.storeys.yaml rviz:=true -->
<launch>
  <arg name="map" default=""/>
  <arg name="storeys" default=""/>
  <arg name="storey" default=""/>
  <arg name="rviz" default="false"/>
  <include file="$(find bim_map_server)/launch/map_server.launch" pass_all_args="true"/>
</launch>
