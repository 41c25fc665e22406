<library path="lib/libbim_map_server_nodelet">
  <class name="bim_map_server/MapServerNodelet" type="bim_map_server::MapServerNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Serves map_server maps (one or a set of storeys): latched map and map_metadata, the static_map
      service, storey switching at run time and room labels as markers.
    </description>
  </class>
</library>
