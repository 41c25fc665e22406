# Graph localizer parameters (defaults of LocalizerConfig; see the README table). Override any of them here
# or with <param> in a launch file.
voxel_filter_size: 0.05
max_points: 400
min_range: 0.1
max_range: 30.0
truncation: 0.03
distance_resolution: 0.025      # m: the signed distance for Ceres on cells at least this fine (the map's, split) ...
plateau_factor: 1.0             # ... and exactly flat (±truncation) farther than this many truncations from a wall surface
occupied_space_weight: 1.0
translation_weight: 0.1
rotation_weight: 0.1
max_num_iterations: 20
match_function_tolerance: 0.001  # the scan match stops when an iteration lowers the cost by less than this share
point_sigma: 0.01              # m: assumed wall-distance noise of a scan point (a match's information)
line_weight: 2.0               # heading from wall directions (straight scan pieces vs the map's walls); 0 = off
line_max_wall_distance: 0.3    # m: a line is used only this close to a map wall ...
line_min_coherence: 0.8        # ... where the map has one clear wall direction ...
line_max_angle: 0.07           # rad ... that the line matches this well at the predicted pose
line_direction_sigma_floor: 0.002  # rad added to each line's fitted direction std
line_loss_scale: 4.0           # Cauchy scale of the line residuals, in stds
line_max_gap: 0.15             # m between neighbouring points of a line
line_max_deviation: 0.05       # m from the line fitted so far
line_min_points: 6
line_min_length: 0.3           # m
window_size: 60
window_max_iterations: 10
window_function_tolerance: 0.001  # the window's solve stops when an iteration lowers the cost by less than this share
scan_to_scan_matches: 2         # scan-to-scan edges per new node (ICP against the nodes 1, stride, ... before it); 0 = off
scan_to_scan_stride: 8
scan_to_scan_point_sigma: 0.01  # m: an edge's information = ICP Hessian / point_sigma^2
scan_to_scan_loss_scale: 0.03   # m: Cauchy scale of the ICP's point-to-line residuals
scan_to_scan_edge_loss_scale: 3.0  # stds: Cauchy scale of the edge in the window
scan_to_scan_max_correspondence_distance: 0.3
scan_to_scan_final_correspondence_distance: 0.1
scan_to_scan_max_iterations: 12
scan_to_scan_max_query_points: 200
scan_to_scan_min_pairs: 40
scan_to_scan_normal_radius: 0.15  # m (a 1-degree laser may want 0.3)
odometry_translation_sigma_per_meter: 0.03
odometry_rotation_sigma_per_radian: 0.1
use_local_submap: false
local_submap_weight: 0.5
motion_filter_max_time_seconds: 0.5
motion_filter_max_distance_meters: 0.05
motion_filter_max_angle_radians: 0.0175
linear_search_window: 1.0
angular_search_window: 0.35
min_score: 0.5
global_localization_min_score: 0.6
lost_score: 0.1
lost_score_relative: 0.6
lost_timeout: 2.0
lost_min_violation: 0.05        # a low score is lost only if the scan contradicts the pose (behind walls) ...
lost_min_contradicting_nodes: 3
lost_timeout_unexplained: 10.0  # ... or stays low this long
lost_violation: 0.15            # lost whatever the score: average share of the scan behind walls (0 = off)
lost_violation_time_constant: 3.0
lost_line_agreement: 0.15       # lost whatever the score: share of the scan's lines on map walls that run along them (0 = off)
lost_line_time_constant: 4.0
lost_line_min_near_walls: 1.0   # lines per node; fewer are not judged
initial_search_timeout: 1.0    # s: a given pose whose search finds nothing is taken as is (odometry-propagated)
relocalization_margin: 0.25    # a relocalization candidate must score this much more than the tracked pose
max_violation_fraction: 0.1    # ... and have less than this share of its scan behind walls (clutter only shortens beams)
violation_distance: 0.2        # m behind the free-space boundary that counts as behind a wall (as-built tolerance + a cell)
relocalization_confirm_time: 1.0  # s a relocalization candidate must keep winning before it is taken (0 = at once)
transform_tolerance: 0.1
scan_tf_timeout: 0.5        # s a scan may wait for odom tf (measured in newer scans) before it is dropped
tf_max_translation_rate: 0.2
tf_max_rotation_rate: 0.1
deskew: true                    # a sweeping laser's beams moved to where the robot was at the stamp (time_increment > 0)
map_sigma: 0.02                 # m: the map's accuracy in the reported covariance (directions the match constrains)
map_sigma_yaw: 0.003            # rad
map_constrained_ratio: 0.05     # a direction counts as constrained above this share of the best one's information
violation_weight: 3.0           # merit = score - this x the share of the scan behind walls (comparing candidates)
search_margin: 0.1              # around a given pose, the search's best must have this much more merit
