// Turns a coverage path of grid cells into robot poses spaced by distance, with headings along the path.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace ogm2pgbm {

struct Pose2D {
  double x = 0.0, y = 0.0, yaw = 0.0;
};

struct WaypointOptions {
  double spacing = 0.25;         // m of travel between consecutive poses
  double smoothing_window = 0.5; // m; moving-average window that takes the grid staircase out of the path
  double max_yaw_step = 0.5;     // rad; larger heading changes get in-place rotation poses in between
};

// Smooths a polyline (keeping its end points), then samples it every `spacing` m of arc length. Each
// pose faces along the path; where the path turns sharply (a dead end) intermediate poses rotate in place.
// `valid(x, y)` rejects smoothed points that cut a corner into an obstacle (the raw point is used).
std::vector<Pose2D> decimateByDistance(const std::vector<Eigen::Vector2d>& polyline, const WaypointOptions& options,
                                       const std::function<bool(double, double)>& valid = nullptr);

}  // namespace ogm2pgbm
