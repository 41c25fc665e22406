// The beam model's sphere-tracing caster against ogm2pgbm's exact RayCaster on the original project's office.
#include <gtest/gtest.h>

#include <random>

#include "gmcl_handoff/beam_caster.h"
#include "test_support.h"

namespace gmcl_handoff {
namespace {

TEST(BeamCaster, AgreesWithTheExactRayCasterWithinACell) {
  const auto map = bim_map_server::loadMap(test::ogmEmptyYaml());
  const ogm2pgbm::RayCaster exact(map);
  const BeamCaster fast(map);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> cx(0, map.width - 1), cy(0, map.height - 1);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), reach(0.5, 10.0);
  int rays = 0, same_end = 0, within = 0, hits = 0;
  while (rays < 20000) {
    const int x = cx(rng), y = cy(rng);
    if (!exact.isFree(x, y)) continue;
    double wx, wy;
    map.cellCenter(x, y, &wx, &wy);
    const double a = angle(rng), r = reach(rng);
    const auto e = exact.cast(wx, wy, a, r), f = fast.cast(wx, wy, a, r);
    ++rays;
    // Both stop for the same reason; the fast one finds the boundary within a cell (it samples the ray
    // at half-cell steps near walls, so it may clip a corner the exact traversal grazes).
    if (e.end == f.end) {
      ++same_end;
      within += std::abs(e.range - f.range) <= 1.0 * map.resolution + 1e-9;
      hits += e.hit();
    }
  }
  std::printf("%d rays: same end %d, range within a cell %d, hits %d\n", rays, same_end, within, hits);
  EXPECT_GE(same_end, rays * 97 / 100);
  EXPECT_GE(within, same_end * 97 / 100);
  EXPECT_GT(hits, rays / 4);
}

TEST(BeamCaster, ManyBeamsFromOneOriginAreTheSameAsOneAtATime) {
  const auto map = bim_map_server::loadMap(test::ogmEmptyYaml());
  const ogm2pgbm::RayCaster exact(map);
  const BeamCaster fast(map);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> cx(0, map.width - 1), cy(0, map.height - 1);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), reach(0.5, 12.0);
  for (int origins = 0; origins < 200;) {
    const int x = cx(rng), y = cy(rng);
    if (!exact.isFree(x, y)) continue;
    ++origins;
    double wx, wy;
    map.cellCenter(x, y, &wx, &wy);
    const size_t n = 1 + origins % 13;  // whole groups of four and a rest
    std::vector<double> dx(n), dy(n), r(n);
    for (size_t i = 0; i < n; ++i) {
      const double a = angle(rng);
      dx[i] = std::cos(a), dy[i] = std::sin(a), r[i] = reach(rng);
    }
    std::vector<ogm2pgbm::RayResult> many(n);
    fast.cast(wx, wy, dx.data(), dy.data(), r.data(), n, many.data());
    for (size_t i = 0; i < n; ++i) {
      const auto one = fast.cast(wx, wy, dx[i], dy[i], r[i]);
      ASSERT_EQ(one.end, many[i].end);
      ASSERT_EQ(one.range, many[i].range);
    }
  }
}

TEST(BeamCaster, ReportsWallsUnknownSpaceAndTheMapEdge) {
  const auto room = test::rectangularRoom(4.0, 3.0, 0.05);  // walls 0.2 m thick, unknown beyond
  const BeamCaster c(room);
  const auto wall = c.cast(0.0, 0.0, 0.0, 10.0);
  EXPECT_EQ(wall.end, ogm2pgbm::RayEnd::kHit);
  EXPECT_NEAR(wall.range, 2.0, 0.05);
  EXPECT_EQ(c.cast(0.0, 0.0, 0.0, 1.5).end, ogm2pgbm::RayEnd::kMaxRange);
  // From inside the wall's far side, outwards: unknown space at once.
  EXPECT_EQ(c.cast(2.25, 0.0, 0.0, 10.0).end, ogm2pgbm::RayEnd::kUnknown);
  EXPECT_EQ(c.cast(100.0, 0.0, 0.0, 10.0).end, ogm2pgbm::RayEnd::kLeftMap);
}

}  // namespace
}  // namespace gmcl_handoff
