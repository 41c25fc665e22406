#include <gtest/gtest.h>

#include "graph_localizer/ceres_scan_matcher.h"
#include "graph_localizer/fast_correlative_scan_matcher.h"
#include "graph_localizer/graph_localizer.h"
#include "graph_localizer/sliding_window.h"
#include "test_world.h"

using namespace graph_localizer;

namespace {

struct World {
  bim_map_server::OccupancyMap map = test::building();
  std::shared_ptr<FrozenMap> frozen = test::frozenMap(map);
  ogm2pgbm::RayCaster caster{map};
};

World& world() {
  static World w;
  return w;
}

std::vector<MatchTarget> targetsAt(const Pose2& p) {
  std::vector<MatchTarget> t;
  for (const FrozenSubmap* s : world().frozen->submapsNear(p.translation(), 2)) t.push_back({s->grid.get(), 1.0});
  return t;
}

}  // namespace

TEST(MatchingGrid, SignedDistanceIsZeroOnTheWallSurface) {
  const MatchingGrid& g = world().frozen->merged();
  auto d = [&](double x, double y) { return g.signedDistance(x - g.gridToWorld().x, y - g.gridToWorld().y); };
  // The outer wall's inner face is at x = 0.2: zero there, the distance in front of it, negative in the wall
  // cells seen from the room.
  const double t = MatchingGridOptions().truncation;  // d' = t tanh(d / t)
  auto sat = [t](double d) { return t * std::tanh(d / t); };
  EXPECT_NEAR(d(0.2, 2.0), 0.0, 0.005);
  EXPECT_NEAR(d(0.25, 2.0), sat(0.05), 0.005);
  EXPECT_NEAR(d(0.3, 2.0), sat(0.1), 0.01);
  EXPECT_NEAR(d(0.175, 2.0), sat(-0.025), 0.005);  // centre of the wall's visible cell row
  EXPECT_GT(d(2.0, 2.0), 0.95 * t);                // far from walls: saturated
}

TEST(MatchingGrid, DepthBeyondTheFreeSpaceGrowsIntoAndPastTheWalls) {
  // What "behind a wall" is measured with: 0 in the room, the distance to the room inside the outer wall
  // (whose cells past the first row the pose-graph map never saw), infinite off the grid (outside the building).
  const MatchingGrid& g = world().frozen->merged();
  EXPECT_EQ(g.depthBeyondFreeAt(Eigen::Vector2d(2.0, 2.0)), 0.0);
  EXPECT_NEAR(g.depthBeyondFreeAt(Eigen::Vector2d(0.175, 2.0)), 0.025, 0.01);
  const double outside = g.depthBeyondFreeAt(Eigen::Vector2d(-0.8, 2.0));
  EXPECT_GT(outside, 0.5);
  EXPECT_GT(g.depthBeyondFreeAt(Eigen::Vector2d(-5.0, 2.0)), 1.0);
}

TEST(CeresScanMatcher, RecoversAKnownOffsetAgainstASubmap) {
  const Pose2 truth(3.0, 2.0, 0.4);
  const auto points = test::scanAt(world().caster, truth);
  ASSERT_GT(points.size(), 100u);
  const CeresScanMatcher matcher;
  for (const Pose2& offset : {Pose2(0.05, -0.04, 0.03), Pose2(-0.08, 0.06, -0.05), Pose2(0.0, 0.1, 0.0)}) {
    const Pose2 start = truth * offset;
    const ScanMatch m = matcher.match(start, start, points, targetsAt(start));
    EXPECT_NEAR(m.pose.x, truth.x, 0.01) << "offset " << offset.x << " " << offset.y << " " << offset.yaw;
    EXPECT_NEAR(m.pose.y, truth.y, 0.01);
    EXPECT_NEAR(m.pose.yaw, truth.yaw, 0.005);
  }
}

TEST(FastCorrelativeScanMatcher, FindsTheTruePoseInTheWholeMap) {
  const FastCorrelativeScanMatcher search(world().frozen->merged(), {});
  for (const Pose2& truth : {Pose2(3.0, 2.0, 0.4), Pose2(10.5, 6.0, -2.5), Pose2(7.5, 1.5, 1.6)}) {
    auto points = test::scanAt(world().caster, truth);
    std::vector<Eigen::Vector2d> few;
    for (size_t i = 0; i < points.size(); i += 2) few.push_back(points[i]);
    const CorrelativeMatch m = search.matchGlobal(few);
    ASSERT_TRUE(m.found);
    EXPECT_NEAR(m.pose.x, truth.x, 0.08) << "truth " << truth.x << " " << truth.y;
    EXPECT_NEAR(m.pose.y, truth.y, 0.08);
    EXPECT_NEAR(normalizeAngle(m.pose.yaw - truth.yaw), 0.0, 0.03);
    EXPECT_GT(m.score, 0.8);
  }
}

TEST(FastCorrelativeScanMatcher, LocalSearchIsDeterministicAndBounded) {
  const FastCorrelativeScanMatcher search(world().frozen->merged(), {});
  const Pose2 truth(11.0, 5.0, 2.0);
  const auto points = test::scanAt(world().caster, truth);
  const Pose2 guess = truth * Pose2(0.6, -0.5, 0.25);
  const CorrelativeMatch a = search.match(guess, 1.0, 0.35, points, 0.5);
  const CorrelativeMatch b = search.match(guess, 1.0, 0.35, points, 0.5);
  ASSERT_TRUE(a.found);
  EXPECT_NEAR(a.pose.distanceTo(truth), 0.0, 0.08);
  EXPECT_EQ(a.pose.x, b.pose.x);
  EXPECT_EQ(a.pose.y, b.pose.y);
  EXPECT_EQ(a.pose.yaw, b.pose.yaw);
  // Outside the window it finds nothing as good.
  const CorrelativeMatch far = search.match(truth * Pose2(3.0, 0.0, 0.0), 0.5, 0.1, points, 0.8);
  EXPECT_FALSE(far.found);
}

TEST(SlidingWindow, KeepsItsSize) {
  SlidingWindowOptions o;
  o.window_size = 30;
  SlidingWindow w(o);
  int evictions = 0;
  for (int i = 0; i < 50; ++i) {
    WindowNode n;
    n.stamp = i;
    n.odom = n.pose = Pose2(0.1 * i, 0.0, 0.0);
    WindowNode out;
    if (w.add(n, &out)) {
      ++evictions;
      EXPECT_DOUBLE_EQ(out.stamp, i - 30);
    }
    w.optimize();
  }
  EXPECT_EQ(w.size(), 30u);
  EXPECT_EQ(evictions, 20);
  EXPECT_DOUBLE_EQ(w.nodes().front().stamp, 20.0);
}

TEST(SlidingWindow, RejectsAnOutlierMatch) {
  SlidingWindow w;
  Eigen::Matrix3d info = Eigen::Matrix3d::Identity() * 1e4;  // 1 cm
  for (int i = 0; i < 20; ++i) {
    WindowNode n;
    n.stamp = i;
    n.odom = Pose2(0.1 * i, 0.0, 0.0);
    n.pose = n.odom;
    // Every match agrees with odometry except one 0.5 m off.
    const Pose2 z = i == 12 ? Pose2(0.1 * i, 0.5, 0.0) : n.odom;
    n.constraints.push_back({-1, Pose2(), z, info});
    w.add(n, nullptr);
  }
  w.optimize();
  EXPECT_NEAR(w.nodes()[12].pose.y, 0.0, 0.03);
}

TEST(Covariance, GrowsAlongADegenerateCorridor) {
  // A long featureless corridor: scans constrain across it, not along it.
  bim_map_server::OccupancyMap corridor(1400, 60, 0.05, 0.0, 0.0, bim_map_server::kUnknown);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 1400; ++x)
      corridor.at(x, y) = (y < 10 || y >= 50 || x < 4 || x >= 1396) ? bim_map_server::kOccupied : bim_map_server::kFree;
  const auto frozen = test::frozenMap(corridor);
  const ogm2pgbm::RayCaster caster(corridor);
  auto covarianceAt = [&](const std::shared_ptr<FrozenMap>& map, const ogm2pgbm::RayCaster& c, Pose2 start) {
    LocalizerConfig cfg;
    cfg.use_local_submap = false;
    GraphLocalizer loc(map, cfg);
    loc.setPose(start, false);
    LocalizerUpdate u;
    for (int i = 0; i <= 40; ++i) {
      const Pose2 p = start * Pose2(0.1 * i, 0.0, 0.0);
      u = loc.addScan(0.1 * i, test::scanAt(c, p), Pose2(0.1 * i, 0.0, 0.0));
    }
    EXPECT_EQ(u.state, LocalizerState::kTracking);
    return u.covariance;
  };
  const Eigen::Matrix3d in_corridor = covarianceAt(frozen, caster, Pose2(30.0, 1.5, 0.0));
  const Eigen::Matrix3d in_room = covarianceAt(world().frozen, world().caster, Pose2(7.0, 6.0, 0.0));
  // Along the corridor (x) far less certain than across it, and than anywhere in the rooms.
  EXPECT_GT(in_corridor(0, 0), 10.0 * in_corridor(1, 1));
  EXPECT_GT(in_corridor(0, 0), 10.0 * in_room(0, 0));
}
