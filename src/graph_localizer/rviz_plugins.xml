<library path="lib/libgraph_localizer_rviz">
  <class name="graph_localizer/LocalizationPanel" type="graph_localizer::LocalizationPanel" base_class_type="rviz::Panel">
    <description>
      Who publishes map -> odom and since when, each localizer's state, score, line agreement and 1-sigma extent,
      the storey (switch_storey), the last events with their reasons; global localization and relocalize here.
    </description>
  </class>
  <class name="graph_localizer/Localization" type="graph_localizer::LocalizationDisplay" base_class_type="rviz::Display">
    <description>
      The localization status as text on a dark plate (fixed size, legible on any background) and the 95 %
      uncertainty of the active localizer's pose (position ellipse, heading wedge).
    </description>
  </class>
</library>
