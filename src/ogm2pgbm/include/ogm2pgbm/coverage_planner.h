// Plans paths that visit every cell of a region (the dilated skeleton), one path per connected part.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ogm2pgbm {

// Wavefront coverage in linear time: a breadth-first wavefront from a goal cell at one end of each
// connected part, then a depth-first sweep from the farthest cell that always steps to the unvisited
// neighbour highest on the wavefront and backtracks along its own trail when boxed in. Every cell is
// entered once and every step is walked at most twice, so the cost is O(cells) (the original planner
// searched for the nearest unvisited cell from scratch at every dead end: O(cells²)).
class CoveragePlanner {
 public:
  // Each path is a sequence of 8-connected cells (x = column, y = row). Parts are ordered by size,
  // largest first.
  std::vector<std::vector<cv::Point>> plan(const cv::Mat1b& region) const;
};

}  // namespace ogm2pgbm
