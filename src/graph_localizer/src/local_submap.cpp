#include "graph_localizer/local_submap.h"

#include "ogm2pgbm/submap_builder.h"

namespace graph_localizer {

LocalSubmap::~LocalSubmap() {
  if (pending_.valid()) pending_.wait();
}

void LocalSubmap::clear() {
  if (pending_.valid()) pending_.wait();
  pending_ = {};
  scans_.clear();
  since_rebuild_ = 0;
  grid_.reset();
}

void LocalSubmap::insert(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) {
  std::vector<Eigen::Vector2d> near;
  for (const auto& p : points)
    if (p.norm() <= options_.max_range) near.push_back(p);
  std::vector<Eigen::Vector2d> kept;
  const size_t m = static_cast<size_t>(std::max(1, options_.max_points));
  for (size_t k = 0; k < std::min(m, near.size()); ++k) kept.push_back(near[k * near.size() / std::min(m, near.size())]);
  scans_.emplace_back(pose, std::move(kept));
  while (static_cast<int>(scans_.size()) > options_.num_range_data) scans_.pop_front();
  if (pending_.valid() && --pending_in_ <= 0) take(pending_.get());
  if (++since_rebuild_ >= options_.rebuild_every && static_cast<int>(scans_.size()) >= options_.rebuild_every) {
    since_rebuild_ = 0;
    if (options_.rebuild_lag <= 0) {
      take(build(scans_, options_, grid_options_));
    } else if (!pending_.valid()) {  // (one rebuild at a time: with rebuild_lag >= rebuild_every, every other)
      pending_ = std::async(std::launch::async, [scans = scans_, o = options_, go = grid_options_] {
        return build(scans, o, go);
      });
      pending_in_ = options_.rebuild_lag;
    }
  }
}

void LocalSubmap::take(std::unique_ptr<MatchingGrid> grid) {
  if (grid) grid_ = std::move(grid);  // an empty rebuild keeps the grid before it
}

std::unique_ptr<MatchingGrid> LocalSubmap::build(const Scans& scans, const LocalSubmapOptions& options,
                                                 const MatchingGridOptions& grid_options) {
  std::vector<ogm2pgbm::RangeData> data;
  Eigen::Vector2d lo = scans.front().first.translation(), hi = lo;
  for (const auto& [pose, pts] : scans) {
    ogm2pgbm::RangeData d;
    d.origin = pose.translation();
    for (const auto& p : pts) d.returns.push_back(pose * p);
    lo = lo.cwiseMin(d.origin);
    hi = hi.cwiseMax(d.origin);
    for (const auto& r : d.returns) lo = lo.cwiseMin(r), hi = hi.cwiseMax(r);
    data.push_back(std::move(d));
  }
  // Cartographer's insertion (hits, and misses along every beam) with its default probabilities.
  ogm2pgbm::ProbabilityGridBuilder builder(options.resolution, lo, hi, 0.55, 0.49);
  for (const auto& d : data) builder.insert(d);
  ogm2pgbm::Submap submap;
  submap.grid = builder.finish();
  if (submap.grid.empty()) return nullptr;
  MatchingGridOptions o = grid_options;
  o.distance_resolution = options.distance_resolution;
  return MatchingGrid::fromSubmap(submap, o);
}

}  // namespace graph_localizer
