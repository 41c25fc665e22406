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
