// A short-lived submap of the most recent scans at their estimated poses: matching against it keeps
// consecutive poses consistent where the BIM has little to offer (clutter, furniture, open halls).
#pragma once

#include <deque>
#include <memory>
#include <vector>

#include "graph_localizer/matching_grid.h"
#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct LocalSubmapOptions {
  int num_range_data = 30;       // scans it holds (Cartographer's submaps.num_range_data)
  int rebuild_every = 15;        // new scans before the grid is rebuilt
  double resolution = 0.05;      // m
  double max_range = 6.0;        // m; farther returns are left out of the local submap
  int max_points = 150;          // per scan, evenly thinned
  int distance_upsampling = 1;   // its own (MatchingGridOptions'): rebuilt every few scans, kept cheap
};

class LocalSubmap {
 public:
  LocalSubmap(const LocalSubmapOptions& options, const MatchingGridOptions& grid_options)
      : options_(options), grid_options_(grid_options) {}
  void clear();
  // A scan (robot-frame points) at its final pose in the map frame.
  void insert(const Pose2& pose, const std::vector<Eigen::Vector2d>& points);
  // The current grid, or nullptr until enough scans are in.
  const MatchingGrid* grid() const { return grid_.get(); }
  size_t size() const { return scans_.size(); }

 private:
  void rebuild();
  LocalSubmapOptions options_;
  MatchingGridOptions grid_options_;
  std::deque<std::pair<Pose2, std::vector<Eigen::Vector2d>>> scans_;
  int since_rebuild_ = 0;
  std::unique_ptr<MatchingGrid> grid_;
};

}  // namespace graph_localizer
