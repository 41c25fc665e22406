#include <gtest/gtest.h>

#include <cmath>

#include "ogm2pgbm/ray_caster.h"

using bim_map_server::OccupancyMap;
using namespace ogm2pgbm;

namespace {

// A 10 m x 6 m room at 0.05 m: walls one cell thick on the border cells, free inside.
OccupancyMap room(double origin_yaw = 0.0) {
  OccupancyMap m(200, 120, 0.05, -1.0, -2.0, bim_map_server::kFree);
  m.origin_yaw = origin_yaw;
  for (int x = 0; x < m.width; ++x) m.at(x, 0) = m.at(x, m.height - 1) = bim_map_server::kOccupied;
  for (int y = 0; y < m.height; ++y) m.at(0, y) = m.at(m.width - 1, y) = bim_map_server::kOccupied;
  return m;
}

}  // namespace

TEST(RayCaster, HitsWallsAtTheirDistance) {
  const OccupancyMap m = room();
  const RayCaster caster(m);
  // From (4, 1): the inner face of the east wall is at x = -1 + 199 * 0.05 = 8.95.
  RayResult r = caster.cast(4.0, 1.0, 0.0, 20.0);
  EXPECT_TRUE(r.hit());
  EXPECT_NEAR(r.range, 4.95, 1e-9);
  // West wall inner face at x = -1 + 0.05 = -0.95.
  r = caster.cast(4.0, 1.0, M_PI, 20.0);
  EXPECT_NEAR(r.range, 4.95, 1e-9);
  // Diagonal: north wall inner face at y = -2 + 119 * 0.05 = 3.95.
  r = caster.cast(4.0, 1.0, M_PI / 4, 20.0);
  EXPECT_NEAR(r.range, 2.95 * std::sqrt(2.0), 1e-6);
}

TEST(RayCaster, ClipsAtMaxRangeInsteadOfTravellingOn) {
  const OccupancyMap m = room();
  const RayCaster caster(m);
  const RayResult r = caster.cast(4.0, 1.0, 0.0, 3.0);
  EXPECT_EQ(r.end, RayEnd::kMaxRange);
  EXPECT_DOUBLE_EQ(r.range, 3.0);
}

TEST(RayCaster, StopsWithoutReturnAtUnknownAndAtTheMapEdge) {
  OccupancyMap m = room();
  for (int y = 40; y < 60; ++y) m.at(199, y) = bim_map_server::kUnknown;  // an opening to the outside
  const RayCaster caster(m);
  RayResult r = caster.cast(4.0, 0.5, 0.0, 20.0);  // y = 0.5 -> row 50
  EXPECT_EQ(r.end, RayEnd::kUnknown);
  EXPECT_NEAR(r.range, 4.95, 1e-9);
  OccupancyMap open(100, 100, 0.1, 0.0, 0.0, bim_map_server::kFree);
  const RayCaster c2(open);
  r = c2.cast(5.0, 5.0, 0.0, 20.0);
  EXPECT_EQ(r.end, RayEnd::kLeftMap);
  EXPECT_NEAR(r.range, 5.0, 1e-9);
}

TEST(RayCaster, HonoursARotatedMapOrigin) {
  // The same room, rotated by 90 degrees: its east wall now lies to the north.
  const OccupancyMap m = room(M_PI / 2);
  const RayCaster caster(m);
  // Grid point (5 m, 3 m) in grid units maps to world (-1 - 3, -2 + 5).
  const RayResult r = caster.cast(-1.0 - 3.0, -2.0 + 5.0, M_PI / 2, 20.0);
  EXPECT_TRUE(r.hit());
  EXPECT_NEAR(r.range, 8.95 - 4.0, 1e-6);
}

TEST(RayCaster, PeopleOccludeTheWall) {
  const OccupancyMap m = room();
  const RayCaster caster(m);
  const std::vector<Disc> people{{6.0, 1.0, 0.25}};
  RayResult r = caster.cast(4.0, 1.0, 0.0, 20.0, people);
  EXPECT_TRUE(r.hit());
  EXPECT_NEAR(r.range, 1.75, 1e-9);
  // A beam that misses the person still sees the wall.
  r = caster.cast(4.0, 1.0, M_PI, 20.0, people);
  EXPECT_NEAR(r.range, 4.95, 1e-9);
  // A person farther than the wall is hidden by it.
  r = caster.cast(4.0, 1.0, 0.0, 20.0, {{12.0, 1.0, 0.25}});
  EXPECT_NEAR(r.range, 4.95, 1e-9);
}

TEST(RayCaster, ScanFollowsTheBeamLayout) {
  const OccupancyMap m = room();
  const RayCaster caster(m);
  const LaserSpec spec = LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
  EXPECT_NEAR(spec.angle(0), -135.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(spec.angle(1080), 135.0 * M_PI / 180.0, 1e-12);
  const auto rays = caster.scan(4.0, 1.0, M_PI / 2, spec);
  ASSERT_EQ(rays.size(), 1081u);
  // The middle beam looks along the sensor's x axis: north here, wall at 2.95 m.
  EXPECT_NEAR(rays[540].range, 2.95, 1e-9);
  const LaserSpec full = LaserSpec::fromFieldOfView(360, 2 * M_PI, 0.06, 10.0);
  EXPECT_NEAR(full.angle_increment, M_PI / 180.0, 1e-12);  // no duplicate beam at +-180 deg
}
