// Straight wall pieces in a scan: runs of neighbouring points (in bearing order) that lie on one line. Their
// directions constrain the heading independently of where the walls are: a partition built 14 cm off its
// BIM position still runs parallel to it, so matching directions is immune to the shifted walls that pull a
// point-to-distance-field match (bench S2: rotational error in the rooms whose partitions moved).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct LineExtractionOptions {
  double max_gap = 0.15;           // m between neighbouring points of one line
  double max_deviation = 0.05;     // m: a point farther from the line fitted so far starts a new line
  int min_points = 6;
  double min_length = 0.3;         // m
  double point_sigma_floor = 0.01; // m: assumed point noise at least (voxel centroids of a 2 cm laser)
};

struct ScanLine {
  Eigen::Vector2d centroid;        // robot frame
  double direction = 0.0;          // rad, of the line in the robot frame, in (-pi/2, pi/2]
  double direction_sigma = 0.0;    // rad: std of `direction` from the fit
  double length = 0.0;             // m between the extreme points
  int points = 0;
};

// `points` in the robot frame in any order (sorted by bearing internally).
std::vector<ScanLine> extractScanLines(const std::vector<Eigen::Vector2d>& points,
                                       const LineExtractionOptions& options = {});

}  // namespace graph_localizer
