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
  // Sweeping lasers (time_increment > 0) measure their beams one after another while the robot moves on: each
  // point is moved to where the robot was at the scan's stamp, by the odometry's motion over the sweep.
  bool deskew = true;
};

// How the robot moved during a scan's sweep: from its pose at the stamp (the first beam) to its pose at the
// last beam, in the robot frame at the stamp (odometry's relative motion); beams in between are interpolated.
struct SweepMotion {
  Pose2 motion;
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
  // `sweep` (optional, used when options.deskew): the robot's motion over the scan; points are then given in the
  // robot frame at the stamp.
  std::vector<Eigen::Vector2d> process(const std::vector<float>& ranges, double angle_min, double angle_increment,
                                       double range_min, double range_max, const Pose2& laser_in_base,
                                       ScanStats* stats = nullptr, const SweepMotion* sweep = nullptr) const;
  bool deskews() const { return options_.deskew; }

 private:
  ScanPreprocessorOptions options_;
};

}  // namespace graph_localizer
