#include <gtest/gtest.h>

#include <cmath>
#include <random>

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

TEST(RayCaster, SkippingFreeBlocksGivesTheSameRangesAsAFineMarch) {
  // Sparse obstacles in a large free area: most rays cross many all-free 16 x 16 blocks.
  OccupancyMap m(400, 300, 0.01, -1.0, 2.0, bim_map_server::kFree);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> ux(0, 399), uy(0, 299);
  for (int k = 0; k < 60; ++k) {
    const int x = ux(rng), y = uy(rng);
    for (int dy = 0; dy < 3; ++dy)
      for (int dx = 0; dx < 3; ++dx)
        if (m.inside(x + dx, y + dy)) m.at(x + dx, y + dy) = bim_map_server::kOccupied;
  }
  for (int y = 100; y < 110; ++y)
    for (int x = 200; x < 260; ++x) m.at(x, y) = bim_map_server::kUnknown;
  const RayCaster caster(m);
  std::uniform_real_distribution<double> px(-0.5, 2.5), py(2.5, 4.5), pa(-M_PI, M_PI);
  int compared = 0;
  for (int k = 0; k < 300; ++k) {
    const double x = px(rng), y = py(rng), a = pa(rng);
    int cx, cy;
    if (!m.worldToCell(x, y, &cx, &cy) || m.at(cx, cy) != bim_map_server::kFree) continue;
    // Reference: march in steps of a thousandth of a cell.
    double ref = 0.0;
    RayEnd ref_end = RayEnd::kMaxRange;
    for (double t = 0.0; t < 3.0; t += 1e-5) {
      int gx, gy;
      if (!m.worldToCell(x + t * std::cos(a), y + t * std::sin(a), &gx, &gy)) {
        ref = t;
        ref_end = RayEnd::kLeftMap;
        break;
      }
      const int v = m.at(gx, gy);
      if (v != bim_map_server::kFree) {
        ref = t;
        ref_end = v == bim_map_server::kOccupied ? RayEnd::kHit : RayEnd::kUnknown;
        break;
      }
      ref = t;
    }
    const RayResult r = caster.cast(x, y, a, 3.0);
    ++compared;
    if (ref_end == RayEnd::kMaxRange) {
      EXPECT_EQ(r.end, RayEnd::kMaxRange);
    } else {
      EXPECT_EQ(r.end, ref_end) << "ray " << k;
      EXPECT_NEAR(r.range, ref, 2e-5) << "ray " << k;
    }
  }
  EXPECT_GT(compared, 200);
}

TEST(RayCaster, AxisParallelBeamsFromACellBoundaryTerminate) {
  // A beam at exactly +-pi has a direction component of 1e-16: from an origin on a cell boundary the block
  // skipping once looped forever here.
  OccupancyMap m(2000, 2000, 0.01, 0.0, 0.0, bim_map_server::kFree);
  for (int y = 0; y < 2000; ++y) m.at(0, y) = m.at(1999, y) = bim_map_server::kOccupied;
  for (int x = 0; x < 2000; ++x) m.at(x, 0) = m.at(x, 1999) = bim_map_server::kOccupied;
  const RayCaster caster(m);
  for (double a : {M_PI, -M_PI, M_PI / 2, -M_PI / 2, 0.0, 3 * M_PI / 2}) {
    const RayResult r = caster.cast(5.6320503162600737, 9.75, a, 30.0);
    ASSERT_TRUE(r.hit()) << a;
    const double expect = std::abs(std::cos(a)) > 0.5 ? (std::cos(a) > 0 ? 19.99 - 5.6320503162600737 : 5.6320503162600737 - 0.01)
                                                       : (std::sin(a) > 0 ? 19.99 - 9.75 : 9.75 - 0.01);
    EXPECT_NEAR(r.range, expect, 1e-6) << a;
  }
}

TEST(LaserSpec, BeamLayoutProblemNamesImpossibleLayouts) {
  const LaserSpec ust = LaserSpec::fromFieldOfView(1081, 1.5 * M_PI, 0.06, 10.0);
  EXPECT_EQ(beamLayoutProblem(ust.angle_min, ust.angle_increment, 1081), "");
  const LaserSpec ring = LaserSpec::fromFieldOfView(720, 2.0 * M_PI, 0.06, 10.0);
  EXPECT_EQ(beamLayoutProblem(ring.angle_min, ring.angle_increment, 720), "");  // a full turn is possible
  EXPECT_EQ(beamLayoutProblem(0.0, 0.0, 1), "");                                // one beam needs no increment
  EXPECT_NE(beamLayoutProblem(std::nan(""), ust.angle_increment, 1081).find("not finite"), std::string::npos);
  EXPECT_NE(beamLayoutProblem(ust.angle_min, INFINITY, 1081).find("not finite"), std::string::npos);
  EXPECT_NE(beamLayoutProblem(ust.angle_min, 0.0, 1081).find("angle_increment is 0"), std::string::npos);
  EXPECT_NE(beamLayoutProblem(ust.angle_min, 3.0 * ust.angle_increment, 1081).find("more than 360"), std::string::npos);
  EXPECT_NE(beamLayoutProblem(ust.angle_min, -3.0 * ust.angle_increment, 1081).find("more than 360"), std::string::npos);
}
