// GMCL's energy map: energies of known rooms, consistency with ray-cast scans, the SER of a true pose.
#include <gtest/gtest.h>

#include <random>

#include "gmcl_handoff/energy_map.h"
#include "test_support.h"

namespace gmcl_handoff {
namespace {

using test::castScan;

EnergyMapConfig config(double clearance = 0.2, int directions = 72) {
  EnergyMapConfig c;
  c.min_clearance = clearance;
  c.directions = directions;
  c.threads = 2;
  return c;
}

size_t nearestTo(const EnergyMap& e, double x, double y) {
  size_t best = 0;
  for (size_t i = 1; i < e.size(); ++i)
    if (std::hypot(e.candidates()[i].x - x, e.candidates()[i].y - y) <
        std::hypot(e.candidates()[best].x - x, e.candidates()[best].y - y))
      best = i;
  return best;
}

TEST(EnergyMap, EnergyInACircularRoomIsOneMinusRadiusOverRangeMax) {
  const auto map = test::circularRoom(2.0, 0.02);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(), 10.0);
  ASSERT_FALSE(e.empty());
  const size_t c = nearestTo(e, 0.0, 0.0);
  ASSERT_LT(std::hypot(e.candidates()[c].x, e.candidates()[c].y), 0.15);
  for (int j = 0; j < e.directions(); j += 9) EXPECT_NEAR(e.energy(c, j), 1.0 - 2.0 / 10.0, 0.01) << j;
  e.setFieldOfView(-0.75 * M_PI, 0.75 * M_PI);  // 270 deg sees the same walls
  for (int j = 0; j < e.directions(); j += 9) EXPECT_NEAR(e.energy(c, j), 0.8, 0.01) << j;
}

TEST(EnergyMap, EnergyAtTheCentreOfARectangleMatchesItsGeometry) {
  const double a = 2.0, b = 3.0;  // half sides of a 4 x 6 m room
  const auto map = test::rectangularRoom(2 * a, 2 * b, 0.02);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(0.2, 360), 10.0);
  const size_t c = nearestTo(e, 0.0, 0.0);
  const double cx = e.candidates()[c].x, cy = e.candidates()[c].y;
  ASSERT_LT(std::hypot(cx, cy), 0.15);
  // The mean of 1 - r/10 over all directions, r = distance to the rectangle's boundary from (cx, cy).
  double sum = 0.0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n, dx = std::cos(t), dy = std::sin(t);
    const double rx = dx > 0 ? (a - cx) / dx : dx < 0 ? (-a - cx) / dx : 1e9;
    const double ry = dy > 0 ? (b - cy) / dy : dy < 0 ? (-b - cy) / dy : 1e9;
    sum += 1.0 - std::min(rx, ry) / 10.0;
  }
  EXPECT_NEAR(e.energy(c, 0), sum / n, 0.01);
}

TEST(EnergyMap, MatchesTheEnergyOfARayCastScanForEveryYaw) {
  const auto map = test::rectangularRoom(5.0, 3.0, 0.05);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(), 10.0);
  const auto spec = test::ust10lx();
  e.setFieldOfView(spec.angle_min, spec.angle_min + spec.angle_increment * (spec.num_beams - 1));
  for (size_t c = 0; c < e.size(); c += 7)
    for (int j = 0; j < e.directions(); j += 5) {
      const RangeScan s = castScan(caster, e.candidates()[c].x, e.candidates()[c].y, j * e.yawStep(), spec);
      EXPECT_NEAR(e.energy(c, j), scanEnergy(s, effectiveLimits(s, -1, -1), e.yawStep()), 0.02) << c << " " << j;
    }
}

TEST(EnergyMap, SimilarEnergyRegionContainsTheTruePose) {
  const auto map = bim_map_server::loadMap(test::ogmEmptyYaml());
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(), 10.0);
  ASSERT_GT(e.size(), 1000u);
  const auto spec = test::ust10lx();
  e.setFieldOfView(spec.angle_min, spec.angle_min + spec.angle_increment * (spec.num_beams - 1));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(-0.09, 0.09), yaw(-M_PI, M_PI);
  size_t total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const size_t c = std::uniform_int_distribution<size_t>(0, e.size() - 1)(rng);
    const double x = e.candidates()[c].x + jitter(rng), y = e.candidates()[c].y + jitter(rng), a = yaw(rng);
    const RangeScan s = castScan(caster, x, y, a, spec);
    const SimilarEnergyRegion ser = e.query(scanEnergy(s, effectiveLimits(s, -1, -1), e.yawStep()), 0.05);
    bool found = false;
    for (size_t k = 0; k < ser.size() && !found; ++k)
      found = ser.candidate[k] == c && ser.yaw_bin[k] == e.yawBin(a);
    EXPECT_TRUE(found) << "pose " << x << " " << y << " " << a;
    total += ser.size();
  }
  // The region is a real restriction of the search space.
  EXPECT_LT(static_cast<double>(total) / 40, 0.5 * e.size() * e.directions());
}

TEST(EnergyMap, KeepsOnlyPositionsWithClearance) {
  const auto map = test::rectangularRoom(4.0, 4.0, 0.05);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(0.5), 10.0);
  ASSERT_FALSE(e.empty());
  for (const auto& c : e.candidates()) {
    EXPECT_LE(std::abs(c.x), 2.0 - 0.5 + 0.05);
    EXPECT_LE(std::abs(c.y), 2.0 - 0.5 + 0.05);
  }
}

TEST(EnergyMap, MapWithoutFreeSpaceHasNoCandidates) {
  bim_map_server::OccupancyMap map(50, 50, 0.05, 0, 0, bim_map_server::kOccupied);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(), 10.0);
  EXPECT_TRUE(e.empty());
  EXPECT_TRUE(e.query(0.5, 0.05).empty());
  std::mt19937_64 rng(1);
  const auto p = e.sample(SimilarEnergyRegion{}, rng);  // no crash, a default pose
  EXPECT_EQ(p.x, 0.0);
}

TEST(EnergyMap, BuildDoesNotDependOnTheThreadCount) {
  const auto map = test::rectangularRoom(6.0, 3.0, 0.05);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMapConfig one = config(), two = config();
  one.threads = 1;
  EnergyMap a(caster, one, 10.0), b(caster, two, 10.0);
  ASSERT_EQ(a.size(), b.size());
  for (size_t c = 0; c < a.size(); ++c)
    for (int j = 0; j < a.directions(); ++j) ASSERT_EQ(a.energy(c, j), b.energy(c, j));
}

TEST(EnergyMap, SamplesLieInTheRegionCells) {
  const auto map = test::rectangularRoom(6.0, 3.0, 0.05);
  const ogm2pgbm::RayCaster caster(map);
  EnergyMap e(caster, config(), 10.0);
  const SimilarEnergyRegion ser = e.query(e.energy(3, 10), 0.01);
  ASSERT_FALSE(ser.empty());
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200; ++i) {
    const auto p = e.sample(ser, rng);
    const long c = e.nearestCandidate(p.x, p.y);
    ASSERT_GE(c, 0);
    bool in = false;
    for (size_t k = 0; k < ser.size() && !in; ++k)
      in = static_cast<long>(ser.candidate[k]) == c && ser.yaw_bin[k] == e.yawBin(p.phi);
    EXPECT_TRUE(in);
    int cx, cy;
    ASSERT_TRUE(map.worldToCell(p.x, p.y, &cx, &cy));
    EXPECT_EQ(map.at(cx, cy), bim_map_server::kFree);
  }
}

}  // namespace
}  // namespace gmcl_handoff
