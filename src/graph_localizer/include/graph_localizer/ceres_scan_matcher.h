// Align a scan with map grids using Ceres: signed-distance cost on bicubically interpolated grids plus
// translation and rotation delta costs towards a prior pose (Cartographer's CeresScanMatcher2D, with a
// distance field instead of the probability grid).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph_localizer/matching_grid.h"
#include "graph_localizer/pose2.h"
#include "graph_localizer/scan_lines.h"

namespace graph_localizer {

struct CeresScanMatcherOptions {
  double occupied_space_weight = 1.0;  // weight of the scan points (all points of one grid share it)
  double translation_weight = 0.1;     // pull towards the prior translation [1/m]
  double rotation_weight = 0.1;        // pull towards the prior heading [1/rad]
  int max_num_iterations = 20;
  // The match stops when an iteration lowers the cost by less than this share (Ceres' function_tolerance).
  // Ceres' 1e-6 ran 11 iterations per match (a tenth hit the cap of 20) for sub-millimetre steps; 1e-3 runs 3
  // (tuning set: pooled RMSE S1/S2/S3 0.98/1.25/1.36 -> 0.96/1.16/1.30 cm, no bag worse by more than 0.01 cm).
  double function_tolerance = 1e-3;
  // Assumed std of a point's distance to its wall [m], for the information matrix of a match.
  double point_sigma = 0.01;  // bench S2-1 0.02 -> 0.01 (with window_size 60): rotational RMSE 0.68 -> 0.49 deg
  // Scan points are not independent (a wall is one observation, not hundreds): the information of a match is
  // that of this many independent points, at most.
  double max_independent_points = 30.0;
  // Heading from wall directions: each straight piece of the scan (scan_lines.h) near a wall of the direction
  // grid whose direction it matches within line_max_angle adds a heading residual, in units of the fit's
  // std (with line_direction_sigma_floor for the map's rasterized walls), times line_weight relative to the
  // scan points' information. 0 switches it off.
  double line_weight = 2.0;
  double line_max_wall_distance = 0.3;    // m from the line's centroid to the nearest wall
  double line_min_coherence = 0.8;        // the map has one clear wall direction there
  double line_max_angle = 0.07;           // rad (4 deg) between the line and the wall at the initial pose
  double line_direction_sigma_floor = 0.002;  // rad
  double line_loss_scale = 4.0;           // Cauchy, in stds
};

// One grid to match against and its weight (frozen submaps 1, the local submap less).
struct MatchTarget {
  const MatchingGrid* grid = nullptr;
  double weight = 1.0;
};

struct ScanMatch {
  Pose2 pose;
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();  // of the scan term alone, in (x, y, yaw)
  double final_cost = 0.0;
  int iterations = 0;
  bool converged = false;
  int lines_used = 0;  // scan lines that added a heading residual
  int lines_near_walls = 0;  // scan lines on a clear map wall (used if their direction also agrees)
};

class CeresScanMatcher {
 public:
  explicit CeresScanMatcher(const CeresScanMatcherOptions& options = {}) : options_(options) {}
  // `points`: scan end points in the robot frame. Starts at `initial`, pulled towards `prior`.
  // `lines` (optional): the scan's straight pieces, associated at `initial` with the walls of `directions` (a
  // grid built with wall directions; default: the first target's grid).
  ScanMatch match(const Pose2& prior, const Pose2& initial, const std::vector<Eigen::Vector2d>& points,
                  const std::vector<MatchTarget>& targets, const std::vector<ScanLine>* lines = nullptr,
                  const MatchingGrid* directions = nullptr) const;

 private:
  // Factor from information units to Ceres cost for a scan of n points (sigma^2 / min(n, cap)).
  double informationToCost(double n) const;
  CeresScanMatcherOptions options_;
};

}  // namespace graph_localizer
