#include "graph_localizer/frozen_map.h"

#include <algorithm>
#include <stdexcept>

#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/submap_renderer.h"

namespace graph_localizer {

namespace {
Pose2 toPose2(const ogm2pgbm::Rigid3& r) { return {r.translation.x(), r.translation.y(), r.yaw()}; }
}  // namespace

std::shared_ptr<FrozenMap> FrozenMap::load(const std::string& path, const MatchingGridOptions& options) {
  ogm2pgbm::PbstreamReadInfo info;
  const ogm2pgbm::PoseGraphMap map = ogm2pgbm::readPbstream(path, {}, &info);
  const ogm2pgbm::ValidationReport report = ogm2pgbm::validate(map, &info);
  if (!report.ok()) throw std::runtime_error("pbstream '" + path + "' is not a usable map: " + report.errors.front());
  try {
    return std::make_shared<FrozenMap>(map, options);
  } catch (const std::exception& e) {
    throw std::runtime_error("pbstream '" + path + "': " + e.what());
  }
}

FrozenMap::FrozenMap(const ogm2pgbm::PoseGraphMap& map, const MatchingGridOptions& options) {
  for (const auto& s : map.submaps) {
    if (!s.finished) {
      ++skipped_unfinished_;  // Cartographer never matches against unfinished submaps either
      continue;
    }
    if (s.grid.empty()) continue;
    FrozenSubmap f;
    f.id = s.id;
    f.global_pose = toPose2(s.global_pose);
    f.grid = MatchingGrid::fromSubmap(s, options);
    submaps_.push_back(std::move(f));
  }
  if (submaps_.empty()) throw std::runtime_error("the map has no finished submap to localize against");
  for (const auto& n : map.nodes) node_poses_.push_back(toPose2(n.global_pose));
  ogm2pgbm::SubmapRenderOptions render;
  render.resolution = submaps_.front().grid->resolution();
  // The same classification as each submap's own grid: any evidence decides. With the renderer's default
  // 0.35 / 0.65 (a picture's thresholds), a room seen by only a few scans (a dead end at the end of the
  // coverage path: Cartographer's miss odds need ~15 scans to reach 0.35) would be unknown, and its walls'
  // free side missing from the fused grid.
  render.free_threshold = options.occupied_probability;
  render.occupied_threshold = options.occupied_probability;
  rendered_ = ogm2pgbm::renderSubmaps(map, render);
  MatchingGridOptions merged_options = options;
  merged_options.wall_directions = true;  // the scan lines are matched against the merged grid
  merged_ = MatchingGrid::fromOccupancyMap(rendered_, merged_options);
}

std::vector<const FrozenSubmap*> FrozenMap::submapsNear(const Eigen::Vector2d& position, size_t max_count) const {
  std::vector<std::pair<double, const FrozenSubmap*>> inside, outside;
  for (const auto& s : submaps_) {
    const double d = (s.global_pose.translation() - position).norm();
    (s.grid->containsWorld(position) ? inside : outside).emplace_back(d, &s);
  }
  auto& pool = inside.empty() ? outside : inside;
  std::sort(pool.begin(), pool.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<const FrozenSubmap*> out;
  for (size_t i = 0; i < pool.size() && i < max_count; ++i) out.push_back(pool[i].second);
  return out;
}

}  // namespace graph_localizer
