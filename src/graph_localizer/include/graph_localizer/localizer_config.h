// Every parameter of the graph localizer, with its default, in one place (ROS parameter names in brackets
// where they differ; names follow Cartographer's where the concept is the same).
#pragma once

#include "graph_localizer/ceres_scan_matcher.h"
#include "graph_localizer/fast_correlative_scan_matcher.h"
#include "graph_localizer/local_submap.h"
#include "graph_localizer/matching_grid.h"
#include "graph_localizer/scan_lines.h"
#include "graph_localizer/scan_preprocessor.h"
#include "graph_localizer/scan_to_scan_matcher.h"
#include "graph_localizer/sliding_window.h"

namespace graph_localizer {

struct LocalizerConfig {
  ScanPreprocessorOptions scan;                  // min_range, max_range, voxel_filter_size, max_points
  int search_max_points = 200;                   // points used by branch and bound (thinned from the scan)
  MatchingGridOptions grid;                      // truncation, likelihood_sigma
  CeresScanMatcherOptions ceres;                 // occupied_space_weight, translation_weight, rotation_weight, line_*
  LineExtractionOptions lines;                   // line_max_gap, line_max_deviation, line_min_points, line_min_length
  FastCorrelativeScanMatcherOptions search;      // linear/angular_search_window, min_score, branch_and_bound_depth
  SlidingWindowOptions window;                   // window_size, odometry sigmas, match_loss_scale
  LocalSubmapOptions local_submap;               // num_range_data, rebuild_every
  // Scan-to-scan edges in the window: each new node is matched (point-to-line ICP) against the nodes 1, stride,
  // stride^2, ... places before it, scan_to_scan_matches of them (0 = off: odometry edges only).
  ScanToScanMatcherOptions scan_to_scan;         // scan_to_scan_* (point_sigma, loss_scale, ...)
  int scan_to_scan_matches = 2;
  int scan_to_scan_stride = 8;
  // A local submap of the localizer's own recent scans as a second match target. Off: built from its own
  // estimates, it carries their errors forward against the frozen map (3D bench tuning set, S1 / S2 / S3:
  // 0.78 / 0.94 / 1.13 cm off, 0.96 / 1.17 / 1.31 cm on).
  bool use_local_submap = false;
  double local_submap_weight = 0.5;              // relative to a frozen submap
  // Scans are matched against the union of all frozen submaps fused into one grid at load time (true), or
  // against the max_submaps_to_match nearest submaps one by one (false). A single submap knows only what was
  // seen while it was built: where its walls end unobserved, matching it invents features (a wall "end" in a
  // featureless corridor), which is one source of the pose jumps Cartographer users report.
  bool match_fused_submaps = true;
  int max_submaps_to_match = 2;                  // frozen submaps per scan when not fused, nearest first

  // The map's own accuracy, in the reported covariance: walls rasterized to a cell and built as the BIM says
  // only within centimetres. An error every match of the same walls shares, so the window's averaging over
  // nodes does not remove it; added in the directions the newest match constrains, the more the fewer walls
  // constrain them (map_sigma^2 x the best direction's information over theirs; along a corridor's axis, beyond
  // map_constrained_ratio, the window's odometry-driven uncertainty is what counts). 0 = the window's alone.
  double map_sigma = 0.02;                       // m
  double map_sigma_yaw = 0.003;                  // rad
  double map_constrained_ratio = 0.05;           // a direction counts as constrained above this share of the best

  // Motion filter (Cartographer's motion_filter): a scan becomes a node once the robot moved this far or this
  // long since the last node; scans in between are covered by odometry.
  double motion_filter_max_time_seconds = 0.5;
  double motion_filter_max_distance_meters = 0.05;
  double motion_filter_max_angle_radians = 0.0175;

  // A match further than this from the odometry prediction is not trusted (no constraint for that node).
  double max_correction_translation = 0.3;       // m
  double max_correction_rotation = 0.26;         // rad

  // Tracking monitor: score = fraction of scan points within inlier_distance of a wall of the frozen map.
  // Lost = the score stays below max(lost_score, lost_score_relative x the typical score) for lost_timeout;
  // the typical score is a slow average while tracking, so clutter that lowers the score everywhere does not
  // read as lost, while a kidnapping (the score halves) does.
  double inlier_distance = 0.08;                 // m
  double lost_score = 0.1;
  double lost_score_relative = 0.6;
  double typical_score_time_constant = 20.0;     // s
  double lost_timeout = 2.0;                     // s
  // A low score alone does not mean lost: in a room whose walls furniture hides, the true pose scores low too.
  // Lost also needs evidence against the pose: at least lost_min_contradicting_nodes nodes of the low stretch
  // with lost_min_violation or more of their scan behind the map's walls (see violation_distance); a low score
  // without it counts as lost only after lost_timeout_unexplained. Back to tracking needs both a good score and
  // less than lost_min_violation behind walls. (Bench S2-1, at the true pose: violation p99 0.007, max 0.023;
  // after a kidnapping 0.3-0.8. Violations alone, with a good score, are not lost: a map that is off the
  // building by more than violation_distance in places, like a SLAM map with drift, has them at the true pose.)
  double lost_min_violation = 0.05;
  int lost_min_contradicting_nodes = 3;
  double lost_timeout_unexplained = 10.0;        // s
  // Whatever the score: an average share of the scan behind the map's walls (time constant
  // lost_violation_time_constant) of lost_violation or more is lost too; back to tracking then also needs the
  // average below lost_min_violation. A look-alike pose in clutter can keep a typical score (bench S3, after a
  // wrong hand-off: averages 0.19-0.24); at the true pose the bench's 16 runs stay below 0.005, on the real
  // Cartographer map of OGM_empty, whose SLAM drift puts rooms 0.3 m off the building, at 0.10. 0 = off.
  double lost_violation = 0.15;
  double lost_violation_time_constant = 3.0;     // s
  // Whatever the score, too: where the scan has straight pieces on the map's walls (on average at least
  // lost_line_min_near_walls per node), hardly any of them running along those walls (the slow average of the
  // used lines over that of the lines near walls, time constant lost_line_time_constant, below
  // lost_line_agreement) is lost; back to tracking then needs the agreement again. A wrong hand-off in clutter
  // (bench S3, GMCL's first hand-off 5 m and 66 deg off, or 0.2 m and 12 deg off) keeps a typical score and
  // little of its scan behind walls, but its lines cross the walls: agreement 0.00-0.08 (median), at the true
  // pose 0.67-0.96 (median), down to 0.18 in heavy clutter (TST S3). Judged once the averages span
  // lost_line_time_constant. 0 = off.
  double lost_line_agreement = 0.15;
  double lost_line_time_constant = 4.0;          // s
  double lost_line_min_near_walls = 1.0;         // lines per node
  // A relocalization candidate (while lost) must score at least the lost threshold and this much more than
  // the tracked pose, and have less than max_violation_fraction of its scan behind the map's walls (further
  // than violation_distance behind the free space's boundary): furniture, clutter and people only shorten
  // beams, so at the true pose hardly any point lies behind a wall, while a look-alike pose has some. Any
  // search result (around a given pose, whole-map) needs less than max_violation_fraction too.
  double relocalization_margin = 0.25;
  double max_violation_fraction = 0.1;
  // The as-built walls may stand up to the building's tolerance off the design (the bench's S2 shifts partitions
  // by 5-15 cm) and the map's raster adds up to a cell: a point within that of the free space's boundary is
  // a wall seen where it stands, not a beam through it.
  double violation_distance = 0.2;               // m
  // A given pose (/initialpose, hand-off, initial_pose_*) is searched around; when no candidate scores well
  // enough for this long, the pose itself (carried along by odometry, refined by Ceres) is taken.
  double initial_search_timeout = 1.0;           // s
  // GMCL's hand-off is taken without a convincing search result (after initial_search_timeout) only if less
  // than this share of the scan lies behind the map's walls at the refined pose.
  double handoff_max_violation_fraction = 0.05;
  double relocalization_period = 1.0;            // s between searches while initializing or lost
  // A relocalization candidate is a jump away from the pose odometry carried: it is taken only once it has kept
  // winning (the acceptance above, refined at every node, carried by odometry) for this long; one node that
  // fails drops it. A look-alike fits one view; the place the robot is at fits the next views too. 0 = at once.
  double relocalization_confirm_time = 1.0;      // s
  // Candidate poses are compared by their merit: the tracking score minus violation_weight x the share of the
  // scan behind the map's walls. A point near a wall supports a pose, one in free space is merely unexplained
  // (furniture the map lacks), one behind a wall is impossible there: a look-alike that lines furniture up
  // with a wall pays for the beams it puts through walls.
  double violation_weight = 3.0;
  // Around a given pose (/initialpose, a hand-off, initial_pose_*) the search's best pose replaces the given
  // pose (refined) only if its merit is this much higher: along a corridor or among look-alike rooms the
  // search's best is anywhere in its window.
  double search_margin = 0.1;
  double lost_global_after = 10.0;               // s lost before whole-map searches start
};

}  // namespace graph_localizer
