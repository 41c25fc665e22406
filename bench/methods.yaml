# The scenario bench's method registry (format: bench/README.md, "Method registry").
# Placeholders: {map} as-designed map yaml, {pbstream} its pose-graph map (ogm2pgbm, made on demand),
# {x0} {y0} {yaw0} the sequence's first ground-truth pose, {seed} {run} {sequence} {bench} {workspace}.
# A method whose required package is not installed (rospack find fails) or whose launch file is missing is
# skipped with the reason in results.md.
# replay: the same method in-process (no ROS master), reading the sequence's bag ({bag}) and writing what the
# nodelet would publish to {estimates}; bench/run --runner replay (the default) uses it where it is given.
methods:
  odometry:
    kind: offline
    estimator: odometry
    description: dead reckoning, the wheel odometry anchored at the first ground-truth pose (the floor every localizer must beat)

  amcl_like:
    kind: tracking
    description: our GMCL nodelet configured as AMCL's defaults (likelihood field with AMCL's z weights and 2 m search, laser_max_beams 30, 500-5000 particles; self-adaptive, optimal and intelligent filters off), started at the true pose
    requires: [gmcl_handoff]
    launch: gmcl_handoff gmcl.launch
    args:
      map: "{map}"
      initial_pose_x: "{x0}"
      initial_pose_y: "{y0}"
      initial_pose_a: "{yaw0}"
      scan: /scan
      use_sim_time: true
      use_ser: false
      use_optimal: false
      use_intelligent: false
      params: "{bench}/amcl_defaults.yaml"
    estimate: {topic: /gmcl_pose}
    stochastic: true
    replay: gmcl_handoff/gmcl_replay --bag {bag} --map {map} --seed {seed} --estimates {estimates}
      --set use_ser=false --set use_optimal=false --set use_intelligent=false --params {bench}/amcl_defaults.yaml

  gmcl:
    kind: tracking
    description: GMCL (all filters on), started at the true pose
    requires: [gmcl_handoff]
    launch: gmcl_handoff gmcl.launch
    args: {map: "{map}", initial_pose_x: "{x0}", initial_pose_y: "{y0}", initial_pose_a: "{yaw0}", scan: /scan, use_sim_time: true}
    estimate: {topic: /gmcl_pose}
    stochastic: true
    replay: gmcl_handoff/gmcl_replay --bag {bag} --map {map} --seed {seed} --estimates {estimates}

  amcl_like_global:
    kind: global
    description: the plain particle filter, global localization (no initial pose)
    requires: [gmcl_handoff]
    launch: gmcl_handoff gmcl.launch
    args: {map: "{map}", global: true, scan: /scan, use_sim_time: true, use_ser: false, use_optimal: false, use_intelligent: false,
           params: "{bench}/amcl_defaults.yaml"}
    estimate: {topic: /gmcl_pose}
    stochastic: true
    replay: gmcl_handoff/gmcl_replay --bag {bag} --map {map} --global --seed {seed} --estimates {estimates}
      --set use_ser=false --set use_optimal=false --set use_intelligent=false --params {bench}/amcl_defaults.yaml

  gmcl_global:
    kind: global
    description: GMCL global localization (particles spread over the similar-energy region)
    requires: [gmcl_handoff]
    launch: gmcl_handoff gmcl.launch
    args: {map: "{map}", global: true, scan: /scan, use_sim_time: true}
    estimate: {topic: /gmcl_pose}
    stochastic: true
    replay: gmcl_handoff/gmcl_replay --bag {bag} --map {map} --global --seed {seed} --estimates {estimates}

  graph_localizer:
    kind: tracking
    description: the graph-based localizer on the pose-graph map from ogm2pgbm, started at the true pose
    requires: [graph_localizer]
    launch: graph_localizer graph_localizer.launch
    args: {pbstream: "{pbstream}", initial_pose_x: "{x0}", initial_pose_y: "{y0}", initial_pose_a: "{yaw0}", scan: /scan, use_sim_time: true}
    estimate: {topic: /graph_pose}
    stochastic: false
    replay: graph_localizer/graph_localizer_replay --bag {bag} --pbstream {pbstream} --estimates {estimates}

  graph_localizer_global:
    kind: global
    description: the graph-based localizer without an initial pose (its own global localization)
    requires: [graph_localizer]
    launch: graph_localizer graph_localizer.launch
    args: {pbstream: "{pbstream}", scan: /scan, use_sim_time: true}
    estimate: {topic: /graph_pose}
    stochastic: false
    replay: graph_localizer/graph_localizer_replay --bag {bag} --pbstream {pbstream} --global --estimates {estimates}

  full_system:
    kind: global
    description: the whole system (launch/localization.launch, one nodelet manager) - GMCL global localization handing over to the graph localizer; the estimate is the system's output, tf map -> odom from whichever localizer is active
    requires: ["{workspace}/launch/localization.launch", bim_map_server, gmcl_handoff, graph_localizer]
    launch: "{workspace}/launch/localization.launch"
    args: {map: "{map}", pbstream: "{pbstream}", scan: /scan, use_sim_time: true, seed: "{seed}", output: log}
    estimate: {tf: [map, odom], time_offset: 0.1}
    stochastic: true
