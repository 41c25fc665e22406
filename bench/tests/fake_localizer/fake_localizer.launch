<!-- The bench tests' fake localizer (see fake_localizer.py). -->
<launch>
  <arg name="offset_x" default="0.0"/>
  <arg name="offset_y" default="0.0"/>
  <arg name="offset_yaw" default="0.0"/>
  <arg name="lost_for" default="0.0"/>
  <arg name="die_after" default="0.0"/>
  <arg name="topic" default="fake_pose"/>
  <arg name="use_sim_time" default="true"/>
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="bench_fake_localizer" type="fake_localizer.py" name="fake_localizer" output="screen" required="true">
    <param name="offset_x" value="$(arg offset_x)"/>
    <param name="offset_y" value="$(arg offset_y)"/>
    <param name="offset_yaw" value="$(arg offset_yaw)"/>
    <param name="lost_for" value="$(arg lost_for)"/>
    <param name="die_after" value="$(arg die_after)"/>
    <remap from="pose" to="$(arg topic)"/>
  </node>
</launch>
