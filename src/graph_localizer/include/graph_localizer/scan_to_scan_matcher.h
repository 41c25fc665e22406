// Scan-to-scan matching (point-to-line ICP) between two nodes of the sliding window: the relative pose of
// two scans taken a moment apart, with its information. Wheel odometry's heading drifts by degrees per metre
// in a turn; two scans of the same room, furniture and clutter included (none of it in the map), fix the
// relative heading to a small fraction of that. These edges hold the window's nodes together, so every node
// gains from the walls any node of the window saw.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct ScanToScanMatcherOptions {
  double max_correspondence_distance = 0.3;    // m: a query point farther from the reference is not paired (first iteration) ...
  double final_correspondence_distance = 0.1;  // ... shrinking to this (m) over the iterations
  int max_iterations = 12;
  double loss_scale = 0.03;       // m: Cauchy scale of the point-to-line residuals (people, newly seen surfaces)
  double point_sigma = 0.01;      // m: each pair's assumed noise (information = the ICP Hessian / point_sigma^2)
  double normal_radius = 0.15;    // m: neighbourhood of a reference point's normal (PCA)
  double max_planarity = 0.2;     // the normal's eigenvalue ratio (small / large): rounder neighbourhoods have no normal
  int min_pairs = 40;             // fewer inlier pairs: no result
  double min_inlier_fraction = 0.3;  // of the query points
  int max_query_points = 200;     // query points used (evenly thinned)
};

struct ScanToScanMatch {
  bool ok = false;
  Pose2 relative;  // the query scan's pose in the reference scan's frame
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();  // of (x, y, yaw) of `relative`
  int pairs = 0;
  double rms = 0.0;  // m, of the inlier pairs' point-to-line distances
};

// A scan prepared as a reference: its points with normals, bucketed in a grid for nearest-point lookups.
class ScanReference {
 public:
  ScanReference(const std::vector<Eigen::Vector2d>& points, const ScanToScanMatcherOptions& options);
  ~ScanReference();
  size_t size() const { return points_.size(); }
  // Matches `query` (points in its own frame) against this scan, starting from `guess` (the query's pose in
  // this scan's frame, e.g. from odometry).
  ScanToScanMatch match(const std::vector<Eigen::Vector2d>& query, const Pose2& guess) const;

 private:
  struct Grid;
  ScanToScanMatcherOptions options_;
  std::vector<Eigen::Vector2d> points_, normals_;
  std::vector<bool> has_normal_;
  std::unique_ptr<Grid> grid_;
};

}  // namespace graph_localizer
