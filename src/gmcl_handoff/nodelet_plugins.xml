<library path="lib/libgmcl_handoff_nodelet">
  <class name="gmcl_handoff/GmclNodelet" type="gmcl_handoff::GmclNodelet" base_class_type="nodelet::Nodelet">
    <description>
      GMCL global localization on MRPT (similar energy regions, optimal and intelligent filters) with a live
      hand-off to the graph localizer: publishes gmcl_pose, particlecloud, ser_cells, map -> odom while active,
      handoff/pose and gmcl/status; goes dormant while graph_localizer/status is TRACKING.
    </description>
  </class>
</library>
