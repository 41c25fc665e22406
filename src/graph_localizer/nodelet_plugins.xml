<library path="lib/libgraph_localizer_nodelet">
  <class name="graph_localizer/GraphLocalizerNodelet" type="graph_localizer::GraphLocalizerNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Tracks the robot on a frozen pose-graph map (.pbstream): Ceres scan matching, sliding-window pose graph,
      branch-and-bound (re)localization; publishes map -> odom, graph_pose and a localized/lost status.
    </description>
  </class>
</library>
