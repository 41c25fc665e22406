# Methods for the bench's own tests: the fake localizer (bench/tests/fake_localizer) next to the odometry
# baseline, through the same registry, launch and playback machinery as the real localizers.
methods:
  odometry:
    kind: offline
    estimator: odometry
  fake_tracking:
    kind: tracking
    description: ground truth + 0.1 m in x and +2 deg (expected RMSE 10 cm / 2 deg)
    package_path: ["{bench}/tests"]
    requires: [bench_fake_localizer]
    launch: "{bench}/tests/fake_localizer/fake_localizer.launch"
    args: {offset_x: 0.1, offset_yaw: 0.0349066, topic: fake_pose, use_sim_time: true}
    estimate: {topic: /fake_pose}
    play_topics: [/scan, /odom, /tf, /tf_static, /ground_truth]
    stochastic: true
  fake_global:
    kind: global
    description: 3 m off for the first 5 s, then ground truth + 0.05 m in y (expected convergence at 5 s)
    package_path: ["{bench}/tests"]
    requires: [bench_fake_localizer]
    launch: "{bench}/tests/fake_localizer/fake_localizer.launch"
    args: {offset_y: 0.05, lost_for: 5.0, topic: fake_global_pose, use_sim_time: true}
    estimate: {topic: /fake_global_pose}
    play_topics: [/scan, /odom, /tf, /tf_static, /ground_truth]
    stochastic: false
  not_installed:
    kind: tracking
    requires: [no_such_localizer_package]
    launch: no_such_localizer_package x.launch
    estimate: {topic: /x_pose}
  fake_dies:
    kind: tracking
    description: the fake localizer exiting after 2 s of data (a crashing node must become a failed run)
    package_path: ["{bench}/tests"]
    requires: [bench_fake_localizer]
    launch: "{bench}/tests/fake_localizer/fake_localizer.launch"
    args: {die_after: 2.0, topic: fake_dead_pose, use_sim_time: true}
    estimate: {topic: /fake_dead_pose}
    play_topics: [/scan, /odom, /tf, /tf_static, /ground_truth]
