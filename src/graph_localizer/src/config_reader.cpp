#include "graph_localizer/config_reader.h"

namespace graph_localizer {

namespace {
template <class T>
void get(const bim_map_server::ParameterSource& source, const std::string& name, T* value) {
  source.get(name, value);
}
}  // namespace

LocalizerConfig readLocalizerConfig(const bim_map_server::ParameterSource& p) {
  LocalizerConfig c;
  get(p, "min_range", &c.scan.min_range);
  get(p, "max_range", &c.scan.max_range);
  get(p, "voxel_filter_size", &c.scan.voxel_filter_size);
  get(p, "max_points", &c.scan.max_points);
  get(p, "deskew", &c.scan.deskew);
  get(p, "search_margin", &c.search_margin);
  get(p, "violation_weight", &c.violation_weight);
  get(p, "map_sigma", &c.map_sigma);
  get(p, "map_sigma_yaw", &c.map_sigma_yaw);
  get(p, "map_constrained_ratio", &c.map_constrained_ratio);
  get(p, "search_max_points", &c.search_max_points);
  get(p, "truncation", &c.grid.truncation);
  get(p, "likelihood_sigma", &c.grid.likelihood_sigma);
  get(p, "occupied_space_weight", &c.ceres.occupied_space_weight);
  get(p, "translation_weight", &c.ceres.translation_weight);
  get(p, "rotation_weight", &c.ceres.rotation_weight);
  get(p, "max_num_iterations", &c.ceres.max_num_iterations);
  get(p, "match_function_tolerance", &c.ceres.function_tolerance);
  get(p, "point_sigma", &c.ceres.point_sigma);
  get(p, "line_weight", &c.ceres.line_weight);
  get(p, "line_max_wall_distance", &c.ceres.line_max_wall_distance);
  get(p, "line_min_coherence", &c.ceres.line_min_coherence);
  get(p, "line_max_angle", &c.ceres.line_max_angle);
  get(p, "line_direction_sigma_floor", &c.ceres.line_direction_sigma_floor);
  get(p, "line_loss_scale", &c.ceres.line_loss_scale);
  get(p, "line_max_gap", &c.lines.max_gap);
  get(p, "line_max_deviation", &c.lines.max_deviation);
  get(p, "line_min_points", &c.lines.min_points);
  get(p, "line_min_length", &c.lines.min_length);
  get(p, "branch_and_bound_depth", &c.search.branch_and_bound_depth);
  get(p, "linear_search_window", &c.search.linear_search_window);
  get(p, "angular_search_window", &c.search.angular_search_window);
  get(p, "min_score", &c.search.min_score);
  get(p, "global_localization_min_score", &c.search.global_localization_min_score);
  get(p, "window_size", &c.window.window_size);
  get(p, "window_max_iterations", &c.window.max_num_iterations);
  get(p, "window_function_tolerance", &c.window.function_tolerance);
  get(p, "odometry_translation_sigma", &c.window.odometry_translation_sigma);
  get(p, "odometry_translation_sigma_per_meter", &c.window.odometry_translation_sigma_per_meter);
  get(p, "odometry_rotation_sigma", &c.window.odometry_rotation_sigma);
  get(p, "odometry_rotation_sigma_per_radian", &c.window.odometry_rotation_sigma_per_radian);
  get(p, "match_loss_scale", &c.window.match_loss_scale);
  get(p, "scan_to_scan_matches", &c.scan_to_scan_matches);
  get(p, "scan_to_scan_stride", &c.scan_to_scan_stride);
  get(p, "scan_to_scan_point_sigma", &c.scan_to_scan.point_sigma);
  get(p, "scan_to_scan_loss_scale", &c.scan_to_scan.loss_scale);
  get(p, "scan_to_scan_max_correspondence_distance", &c.scan_to_scan.max_correspondence_distance);
  get(p, "scan_to_scan_final_correspondence_distance", &c.scan_to_scan.final_correspondence_distance);
  get(p, "scan_to_scan_max_iterations", &c.scan_to_scan.max_iterations);
  get(p, "scan_to_scan_max_query_points", &c.scan_to_scan.max_query_points);
  get(p, "scan_to_scan_min_pairs", &c.scan_to_scan.min_pairs);
  get(p, "scan_to_scan_normal_radius", &c.scan_to_scan.normal_radius);
  get(p, "scan_to_scan_edge_loss_scale", &c.window.scan_to_scan_loss_scale);
  get(p, "use_local_submap", &c.use_local_submap);
  get(p, "local_submap_weight", &c.local_submap_weight);
  get(p, "local_submap_num_range_data", &c.local_submap.num_range_data);
  get(p, "distance_resolution", &c.grid.distance_resolution);
  get(p, "plateau_factor", &c.grid.plateau_factor);
  get(p, "local_submap_rebuild_every", &c.local_submap.rebuild_every);
  get(p, "local_submap_max_range", &c.local_submap.max_range);
  get(p, "local_submap_max_points", &c.local_submap.max_points);
  get(p, "local_submap_rebuild_lag", &c.local_submap.rebuild_lag);
  get(p, "match_fused_submaps", &c.match_fused_submaps);
  get(p, "max_submaps_to_match", &c.max_submaps_to_match);
  get(p, "motion_filter_max_time_seconds", &c.motion_filter_max_time_seconds);
  get(p, "motion_filter_max_distance_meters", &c.motion_filter_max_distance_meters);
  get(p, "motion_filter_max_angle_radians", &c.motion_filter_max_angle_radians);
  get(p, "max_correction_translation", &c.max_correction_translation);
  get(p, "max_correction_rotation", &c.max_correction_rotation);
  get(p, "inlier_distance", &c.inlier_distance);
  get(p, "lost_score", &c.lost_score);
  get(p, "lost_score_relative", &c.lost_score_relative);
  get(p, "lost_timeout", &c.lost_timeout);
  get(p, "lost_min_violation", &c.lost_min_violation);
  get(p, "lost_min_contradicting_nodes", &c.lost_min_contradicting_nodes);
  get(p, "lost_timeout_unexplained", &c.lost_timeout_unexplained);
  get(p, "lost_violation", &c.lost_violation);
  get(p, "lost_violation_time_constant", &c.lost_violation_time_constant);
  get(p, "lost_line_agreement", &c.lost_line_agreement);
  get(p, "lost_line_time_constant", &c.lost_line_time_constant);
  get(p, "lost_line_min_near_walls", &c.lost_line_min_near_walls);
  get(p, "handoff_max_violation_fraction", &c.handoff_max_violation_fraction);
  get(p, "relocalization_margin", &c.relocalization_margin);
  get(p, "initial_search_timeout", &c.initial_search_timeout);
  get(p, "max_violation_fraction", &c.max_violation_fraction);
  get(p, "violation_distance", &c.violation_distance);
  get(p, "relocalization_period", &c.relocalization_period);
  get(p, "relocalization_confirm_time", &c.relocalization_confirm_time);
  get(p, "lost_global_after", &c.lost_global_after);
  return c;
}

TransformSmootherOptions readSmootherOptions(const bim_map_server::ParameterSource& p) {
  TransformSmootherOptions o;
  get(p, "tf_max_translation_rate", &o.max_translation_rate);
  get(p, "tf_max_rotation_rate", &o.max_rotation_rate);
  return o;
}

}  // namespace graph_localizer
