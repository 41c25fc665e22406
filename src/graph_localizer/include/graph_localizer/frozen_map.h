// The frozen pose-graph map: the pbstream's finished submaps prepared for matching, and one merged grid of
// the whole map for scoring and branch-and-bound search.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "graph_localizer/matching_grid.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace graph_localizer {

struct FrozenSubmap {
  ogm2pgbm::SubmapId id;
  Pose2 global_pose;  // the submap's origin in the map frame
  std::unique_ptr<MatchingGrid> grid;
};

class FrozenMap {
 public:
  // Reads and validates the pbstream (throws ogm2pgbm::PbstreamError / std::runtime_error naming the file).
  static std::shared_ptr<FrozenMap> load(const std::string& pbstream_path, const MatchingGridOptions& options);
  FrozenMap(const ogm2pgbm::PoseGraphMap& map, const MatchingGridOptions& options);

  const std::vector<FrozenSubmap>& submaps() const { return submaps_; }
  const MatchingGrid& merged() const { return *merged_; }
  const bim_map_server::OccupancyMap& rendered() const { return rendered_; }
  // Up to `max_count` submaps to match a scan taken at `position` against: those whose grid contains it,
  // nearest origin first; if none contains it, the nearest ones.
  std::vector<const FrozenSubmap*> submapsNear(const Eigen::Vector2d& position, size_t max_count) const;
  // Trajectory nodes of the map (for rviz).
  const std::vector<Pose2>& nodePoses() const { return node_poses_; }
  size_t numSkippedUnfinished() const { return skipped_unfinished_; }

 private:
  std::vector<FrozenSubmap> submaps_;
  bim_map_server::OccupancyMap rendered_;
  std::unique_ptr<MatchingGrid> merged_;
  std::vector<Pose2> node_poses_;
  size_t skipped_unfinished_ = 0;
};

}  // namespace graph_localizer
