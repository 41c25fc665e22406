<!-- The whole localization system (localization.launch) on a recorded bag: rosbag play with clock, sim time.

     roslaunch launch/bag_playback.launch bag:=RUN.bag map:=MAP.yaml pbstream:=MAP.pbstream [rviz:=true]
     roslaunch launch/bag_playback.launch bag:=RUN.bag storeys:=maps/AC20-FZK-Haus/AC20-FZK-Haus.storeys.yaml
     Options:  rate:=1.0  delay:=3 (s before playback: the nodelets load the maps)  start:=0 (s into the bag)
               topics:="/scan /tf /tf_static /odom" (play only these; default: all, and a bag holding a recorded
               map -> odom of another localizer must be filtered this way)
               record:=true [record_bag:=OUT.bag]: record graph_pose, gmcl_pose, handoff/pose, both status
               topics, tf (incl. map -> odom), odom and ground_truth for evaluation (e.g. evo_ape bag)
               exit_at_end:=true: stop everything when the bag ends (the recording is closed cleanly)
               any localization.launch argument (initial_pose_*, frames, scan, laser_pose, seed, ...)
-->
<launch>
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="delay" default="3"/>
  <arg name="start" default="0"/>
  <arg name="topics" default=""/>
  <arg name="record" default="false"/>
  <arg name="record_bag" default="$(env PWD)/localization_output.bag"/>
  <arg name="exit_at_end" default="false"/>

  <arg name="map" default=""/>
  <arg name="pbstream" default=""/>
  <arg name="storeys" default=""/>
  <arg name="storey" default=""/>
  <arg name="initial_pose_x" default=""/>
  <arg name="initial_pose_y" default=""/>
  <arg name="initial_pose_a" default=""/>
  <arg name="scan" default="/scan"/>
  <arg name="odom" default="/odom"/>         <!-- recorded with record:=true (map -> odom composed with it gives poses) -->
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="laser_frame" default="laser"/>
  <arg name="laser_pose" default=""/>
  <arg name="odom_model_type" default="diff"/>
  <arg name="gmcl_params" default=""/>
  <arg name="graph_config" default="$(find graph_localizer)/config/graph_localizer.yaml"/>
  <arg name="seed" default="0"/>
  <arg name="output" default="screen"/>
  <arg name="rviz" default="false"/>

  <include file="$(dirname)/localization.launch">
    <arg name="use_sim_time" value="true"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="pbstream" value="$(arg pbstream)"/>
    <arg name="storeys" value="$(arg storeys)"/>
    <arg name="storey" value="$(arg storey)"/>
    <arg name="initial_pose_x" value="$(arg initial_pose_x)"/>
    <arg name="initial_pose_y" value="$(arg initial_pose_y)"/>
    <arg name="initial_pose_a" value="$(arg initial_pose_a)"/>
    <arg name="scan" value="$(arg scan)"/>
    <arg name="map_frame" value="$(arg map_frame)"/>
    <arg name="odom_frame" value="$(arg odom_frame)"/>
    <arg name="base_frame" value="$(arg base_frame)"/>
    <arg name="laser_frame" value="$(arg laser_frame)"/>
    <arg name="laser_pose" value="$(arg laser_pose)"/>
    <arg name="odom_model_type" value="$(arg odom_model_type)"/>
    <arg name="gmcl_params" value="$(arg gmcl_params)"/>
    <arg name="graph_config" value="$(arg graph_config)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>

  <arg name="_topics" value="$(eval ('--topics ' + arg('topics')) if arg('topics') else '')"/>
  <node pkg="rosbag" type="play" name="player" output="$(arg output)" required="$(arg exit_at_end)"
        args="--clock -d $(arg delay) -r $(arg rate) -s $(arg start) $(arg bag) $(arg _topics)"/>

  <node if="$(arg record)" pkg="rosbag" type="record" name="recorder" output="$(arg output)"
        args="-O $(arg record_bag) /graph_pose /gmcl_pose /handoff/pose /gmcl/status /graph_localizer/status /storey /tf /tf_static $(arg odom) /ground_truth"/>
</launch>
