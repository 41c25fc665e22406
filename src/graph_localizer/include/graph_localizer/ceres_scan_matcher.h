// Align a scan with map grids using Ceres: signed-distance cost on bicubically interpolated grids plus
// translation and rotation delta costs towards a prior pose (Cartographer's CeresScanMatcher2D, with a
// distance field instead of the probability grid).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph_localizer/matching_grid.h"
#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct CeresScanMatcherOptions {
  double occupied_space_weight = 1.0;  // weight of the scan points (all points of one grid share it)
  double translation_weight = 0.1;     // pull towards the prior translation [1/m]
  double rotation_weight = 0.1;        // pull towards the prior heading [1/rad]
  int max_num_iterations = 20;
  // Assumed std of a point's distance to its wall [m], for the information matrix of a match.
  double point_sigma = 0.01;  // bench S2-1 0.02 -> 0.01 (with window_size 60): rotational RMSE 0.68 -> 0.49 deg
  // Scan points are not independent (a wall is one observation, not hundreds): the information of a match is
  // that of this many independent points, at most.
  double max_independent_points = 30.0;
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
};

class CeresScanMatcher {
 public:
  explicit CeresScanMatcher(const CeresScanMatcherOptions& options = {}) : options_(options) {}
  // `points`: scan end points in the robot frame. Starts at `initial`, pulled towards `prior`.
  ScanMatch match(const Pose2& prior, const Pose2& initial, const std::vector<Eigen::Vector2d>& points,
                  const std::vector<MatchTarget>& targets) const;

 private:
  CeresScanMatcherOptions options_;
};

}  // namespace graph_localizer
