// A short-lived submap of the most recent scans at their estimated poses: matching against it keeps
// consecutive poses consistent where the BIM has little to offer (clutter, furniture, open halls).
#pragma once

#include <deque>
#include <future>
#include <memory>
#include <vector>

#include "graph_localizer/matching_grid.h"
#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct LocalSubmapOptions {
  // Scans it holds (Cartographer's submaps.num_range_data): the nodes that left the sliding window, ~20 s of
  // driving. A long memory carries the pose through rooms whose map the world contradicts (bench, 16 runs: 30
  // scans S2 3.03 cm mean / 5.30 max, 500 scans 2.27 / 3.51).
  int num_range_data = 500;
  int rebuild_every = 60;        // new scans before the grid is rebuilt
  double resolution = 0.05;      // m
  double max_range = 6.0;        // m; farther returns are left out of the local submap
  int max_points = 150;          // per scan, evenly thinned
  double distance_resolution = 0.0;  // its own (MatchingGridOptions'): the map's cells, rebuilt often
  // The grid is rebuilt on a worker thread and taken this many scans after its rebuild started (waiting for it
  // if need be: the result depends on the scans only, never on timing); 0 = rebuilt in the caller's thread.
  int rebuild_lag = 10;
};

class LocalSubmap {
 public:
  LocalSubmap(const LocalSubmapOptions& options, const MatchingGridOptions& grid_options)
      : options_(options), grid_options_(grid_options) {}
  ~LocalSubmap();
  void clear();
  // A scan (robot-frame points) at its final pose in the map frame.
  void insert(const Pose2& pose, const std::vector<Eigen::Vector2d>& points);
  // The current grid, or nullptr until enough scans are in.
  const MatchingGrid* grid() const { return grid_.get(); }
  size_t size() const { return scans_.size(); }

 private:
  void take(std::unique_ptr<MatchingGrid> grid);
  using Scans = std::deque<std::pair<Pose2, std::vector<Eigen::Vector2d>>>;
  static std::unique_ptr<MatchingGrid> build(const Scans& scans, const LocalSubmapOptions& options,
                                             const MatchingGridOptions& grid_options);
  LocalSubmapOptions options_;
  MatchingGridOptions grid_options_;
  Scans scans_;
  int since_rebuild_ = 0;
  std::unique_ptr<MatchingGrid> grid_;
  std::future<std::unique_ptr<MatchingGrid>> pending_;  // a rebuild on the worker thread
  int pending_in_ = 0;                                   // scans until it is taken
};

}  // namespace graph_localizer
