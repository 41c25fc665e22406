// Turns a laser scan into the points the matchers use: invalid beams dropped, range-filtered, in the robot
// frame, voxel-downsampled (PCL) and capped in number.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct ScanPreprocessorOptions {
  double min_range = 0.1;          // m; closer returns (the robot itself) are dropped
  double max_range = 30.0;         // m; farther returns are dropped (the laser's range_max applies too)
  double voxel_filter_size = 0.05; // m (Cartographer's voxel_filter_size is 0.025)
  int max_points = 400;            // evenly thinned beyond this, in beam order
};

// Counts of what the preprocessor threw away (for throttled diagnostics).
struct ScanStats {
  size_t beams = 0, invalid = 0, out_of_range = 0, points = 0;
  std::string bad_geometry;  // why the beam layout is impossible (NaN or zero angle_increment, more than a
                             // full turn, non-finite angle_min); the scan is then dropped whole
};

class ScanPreprocessor {
 public:
  explicit ScanPreprocessor(const ScanPreprocessorOptions& options = {}) : options_(options) {}
  // `ranges[i]` at angle angle_min + i * increment in the laser frame; `laser_in_base` mounts the laser.
  // NaN, +-Inf, and ranges outside [max(min_range, range_min), min(max_range, range_max)] are dropped.
  std::vector<Eigen::Vector2d> process(const std::vector<float>& ranges, double angle_min, double angle_increment,
                                       double range_min, double range_max, const Pose2& laser_in_base,
                                       ScanStats* stats = nullptr) const;

 private:
  ScanPreprocessorOptions options_;
};

}  // namespace graph_localizer
