// A small asymmetric building and a simulated robot in it, for the localizer's tests.
#pragma once

#include <random>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "graph_localizer/frozen_map.h"
#include "graph_localizer/scan_preprocessor.h"
#include "ogm2pgbm/pipeline.h"
#include "ogm2pgbm/ray_caster.h"

namespace graph_localizer {
namespace test {

// 14 x 9 m: two rooms, a corridor, a pillar and a niche, walls 0.2 m, at 0.05 m; unknown outside.
inline bim_map_server::OccupancyMap building() {
  using bim_map_server::kFree;
  using bim_map_server::kOccupied;
  bim_map_server::OccupancyMap m(340, 220, 0.05, -1.0, -1.0, bim_map_server::kUnknown);
  auto fill = [&](double x0, double y0, double x1, double y1, int8_t v) {
    for (int y = static_cast<int>(std::lround((y0 + 1.0) / 0.05)); y < static_cast<int>(std::lround((y1 + 1.0) / 0.05)); ++y)
      for (int x = static_cast<int>(std::lround((x0 + 1.0) / 0.05)); x < static_cast<int>(std::lround((x1 + 1.0) / 0.05)); ++x) m.at(x, y) = v;
  };
  fill(0.0, 0.0, 14.0, 9.0, kOccupied);
  fill(0.2, 0.2, 13.8, 8.8, kFree);
  fill(6.0, 0.2, 6.2, 5.5, kOccupied);    // partition between the rooms, open above y = 5.5 ...
  fill(6.0, 6.5, 6.2, 8.8, kOccupied);    // ... with a 1 m door
  fill(0.2, 5.5, 4.0, 5.7, kOccupied);    // a wall in the left room
  fill(9.0, 3.0, 9.6, 3.6, kOccupied);    // a pillar
  fill(13.8, 2.0, 14.0, 3.0, kFree);      // a niche in the outer wall
  fill(14.0, 1.8, 14.6, 3.2, kOccupied);
  fill(14.0, 2.0, 14.4, 3.0, kFree);
  return m;
}

inline std::shared_ptr<FrozenMap> frozenMap(const bim_map_server::OccupancyMap& m, const MatchingGridOptions& o = {}) {
  ogm2pgbm::Ogm2PgbmOptions options;
  options.threads = 1;
  const ogm2pgbm::Ogm2PgbmResult r = ogm2pgbm::Ogm2PgbmPipeline(options).run(m);
  return std::make_shared<FrozenMap>(r.map, o);
}

// A Hokuyo UST-10LX-like scan at `pose` (laser = robot frame), with Gaussian range noise.
inline std::vector<Eigen::Vector2d> scanAt(const ogm2pgbm::RayCaster& caster, const Pose2& pose, std::mt19937* rng = nullptr,
                                           double sigma = 0.0, const std::vector<ogm2pgbm::Disc>& people = {}) {
  const ogm2pgbm::LaserSpec spec = ogm2pgbm::LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
  const auto rays = caster.scan(pose.x, pose.y, pose.yaw, spec, people);
  std::vector<float> ranges(rays.size());
  std::normal_distribution<double> noise(0.0, sigma);
  for (size_t i = 0; i < rays.size(); ++i)
    ranges[i] = rays[i].hit() ? static_cast<float>(rays[i].range + (rng ? noise(*rng) : 0.0))
                              : std::numeric_limits<float>::infinity();
  return ScanPreprocessor().process(ranges, spec.angle_min, spec.angle_increment, spec.range_min, spec.range_max, Pose2());
}

}  // namespace test
}  // namespace graph_localizer
