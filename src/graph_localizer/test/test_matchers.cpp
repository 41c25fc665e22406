#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <string>

#include "graph_localizer/ceres_scan_matcher.h"
#include "graph_localizer/fast_correlative_scan_matcher.h"
#include "graph_localizer/graph_localizer.h"
#include "graph_localizer/local_submap.h"
#include "graph_localizer/scan_lines.h"
#include "graph_localizer/scan_to_scan_matcher.h"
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

TEST(CeresScanMatcher, AWallSeenInsideAThickMapWallDoesNotPullOntoItsFarFace) {
  // A 25 cm thick map wall (x 0.8-1.05) between two rooms; the world's wall stands 15 cm back from its near face
  // (a partition built off its BIM position): the scan's points lie 10 cm from the far face. They must not pull
  // the pose (prior at the truth, start 2 cm off towards the far face) onto that face, 10 cm off.
  bim_map_server::OccupancyMap m(40, 20, 0.05, 0.0, 0.0, bim_map_server::kFree);
  for (int y = 0; y < 20; ++y)
    for (int x = 16; x < 21; ++x) m.at(x, y) = bim_map_server::kOccupied;
  std::vector<Eigen::Vector2d> points;
  for (double y = 0.2; y <= 0.8; y += 0.02) points.emplace_back(0.95, y);
  const Pose2 truth(0.0, 0.0, 0.0), start(0.02, 0.0, 0.0);
  auto matched_x = [&](const MatchingGridOptions& o) {
    const auto grid = MatchingGrid::fromOccupancyMap(m, o);
    return CeresScanMatcher().match(truth, start, points, {{grid.get(), 1.0}}).pose.x;
  };
  EXPECT_LT(std::abs(matched_x(MatchingGridOptions())), 0.021);
  // The plain tanh on the map's 5 cm cells: bicubic interpolation lets the far face reach the points.
  MatchingGridOptions plain;
  plain.distance_resolution = 0.0;
  plain.plateau_factor = 0.0;
  EXPECT_GT(matched_x(plain), 0.06);
  // The lattice: 5 cm cells split in two, 10 cm in four; 1 cm cells kept (memory on fine maps).
  EXPECT_DOUBLE_EQ(MatchingGrid::fromOccupancyMap(m, MatchingGridOptions())->distanceResolution(), 0.025);
  EXPECT_DOUBLE_EQ(MatchingGrid::fromOccupancyMap(bim_map_server::OccupancyMap(8, 4, 0.1, 0.0, 0.0, bim_map_server::kFree),
                                                  MatchingGridOptions())->distanceResolution(), 0.025);
  EXPECT_DOUBLE_EQ(MatchingGrid::fromOccupancyMap(bim_map_server::OccupancyMap(80, 40, 0.01, 0.0, 0.0, bim_map_server::kFree),
                                                  MatchingGridOptions())->distanceResolution(), 0.01);
}

TEST(ScanLines, FindTheWallsOfARoomWithTheirDirections) {
  // Every wall of the test building runs along x or y: at heading 0.4 each line's direction in the map frame
  // must be 0 or 90 degrees, within the std its fit claims (plus the 2 cm range noise's share).
  std::mt19937 rng(3);
  const Pose2 pose(3.0, 2.0, 0.4);
  const auto lines = extractScanLines(test::scanAt(world().caster, pose, &rng, 0.02));
  int long_lines = 0;
  for (const ScanLine& l : lines) {
    const double world_direction = pose.yaw + l.direction;
    const double off = std::min(std::abs(normalizeLineAngle(world_direction)),
                                std::abs(normalizeLineAngle(world_direction - M_PI / 2)));
    EXPECT_LT(off, 4.0 * l.direction_sigma + 0.005) << "line at " << l.centroid.transpose() << ", " << l.points << " points";
    EXPECT_GT(l.direction_sigma, 0.0);
    EXPECT_GE(l.length, LineExtractionOptions().min_length);
    long_lines += l.length > 1.0;
  }
  EXPECT_GE(long_lines, 3);
  EXPECT_NEAR(normalizeLineAngle(M_PI - 0.01), -0.01, 1e-12);  // lines have no sign
  EXPECT_NEAR(normalizeLineAngle(0.01 - M_PI / 2), 0.01 - M_PI / 2, 1e-12);
  EXPECT_TRUE(extractScanLines({}).empty());
  // Points that are not finite are left out (a NaN would break the bearing order).
  std::vector<Eigen::Vector2d> wall;
  for (int k = 0; k < 20; ++k) wall.emplace_back(2.0, -0.5 + 0.05 * k);
  wall.insert(wall.begin() + 7, Eigen::Vector2d(std::nan(""), 1.0));
  const auto one = extractScanLines(wall);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one.front().points, 20);
  EXPECT_NEAR(std::abs(one.front().direction), M_PI / 2, 1e-9);
}

TEST(MatchingGrid, WallDirectionFollowsTheWalls) {
  const MatchingGrid& g = world().frozen->merged();
  double direction = 0.0, coherence = 0.0;
  ASSERT_TRUE(g.wallDirectionAt(Eigen::Vector2d(0.3, 2.0), &direction, &coherence));  // before the west wall
  EXPECT_NEAR(std::abs(direction), M_PI / 2, 0.01);
  EXPECT_GT(coherence, 0.95);
  ASSERT_TRUE(g.wallDirectionAt(Eigen::Vector2d(3.0, 0.3), &direction, &coherence));  // before the south wall
  EXPECT_NEAR(direction, 0.0, 0.01);
  EXPECT_GT(coherence, 0.95);
  double corner = 1.0;
  ASSERT_TRUE(g.wallDirectionAt(Eigen::Vector2d(0.25, 0.25), &direction, &corner));  // in the corner: no one direction
  EXPECT_LT(corner, 0.8);
  EXPECT_FALSE(g.wallDirectionAt(Eigen::Vector2d(-50.0, 2.0), &direction, &coherence));
}

TEST(MatchingGrid, WallDirectionAlongASegmentIsTheClearestOne) {
  // The west wall (x = 0.2) meets the left room's wall (y 5.5-5.7) in a T-junction: just below it the point
  // direction is skewed by the junction's corner; along a 1 m piece of the west wall centred there, the
  // clearest sample gives the wall's own direction.
  const MatchingGrid& g = world().frozen->merged();
  double at = 0.0, at_coherence = 0.0, along = 0.0, coherence = 0.0;
  ASSERT_TRUE(g.wallDirectionAt(Eigen::Vector2d(0.2, 5.33), &at, &at_coherence));
  EXPECT_GT(std::abs(normalizeLineAngle(at - M_PI / 2)), 0.03);
  ASSERT_TRUE(g.wallDirectionAlong(Eigen::Vector2d(0.2, 4.83), Eigen::Vector2d(0.2, 5.83), &along, &coherence));
  EXPECT_NEAR(normalizeLineAngle(along - M_PI / 2), 0.0, 0.002);
  EXPECT_GT(coherence, 0.99);
  EXPECT_GT(coherence, at_coherence);
  EXPECT_FALSE(g.wallDirectionAlong(Eigen::Vector2d(-50.0, 2.0), Eigen::Vector2d(-49.0, 2.0), &along, &coherence));
}

TEST(CeresScanMatcher, WallDirectionsAddHeadingInformationOnlyWhereTheyAgree) {
  const Pose2 truth(3.0, 2.0, 0.4);
  const auto points = test::scanAt(world().caster, truth);
  const auto lines = extractScanLines(points);
  const CeresScanMatcher matcher;
  // The localizer matches lines against the frozen map's merged grid (the only one with wall directions).
  const std::vector<MatchTarget> merged{{&world().frozen->merged(), 1.0}};
  const ScanMatch without = matcher.match(truth, truth, points, merged);
  const ScanMatch with = matcher.match(truth, truth, points, merged, &lines);
  EXPECT_GE(with.lines_used, 3);
  EXPECT_GT(with.information(2, 2), without.information(2, 2));
  EXPECT_NEAR(with.pose.yaw, truth.yaw, 0.002);
  // 6 degrees off, no line runs along the wall it lies on (line_max_angle 4 degrees): none is used, the
  // points alone pull the heading back.
  const Pose2 off(truth.x, truth.y, truth.yaw + 0.105);
  const ScanMatch far = matcher.match(off, off, points, merged, &lines);
  EXPECT_EQ(far.lines_used, 0);
  // Switched off: no line residuals.
  CeresScanMatcherOptions o;
  o.line_weight = 0.0;
  EXPECT_EQ(CeresScanMatcher(o).match(truth, truth, points, merged, &lines).lines_used, 0);
  // A submap grid has no wall directions: no line is used against it, unless the merged grid gives them (the
  // localizer matching single submaps, match_fused_submaps false).
  EXPECT_EQ(matcher.match(truth, truth, points, targetsAt(truth), &lines).lines_used, 0);
  EXPECT_EQ(matcher.match(truth, truth, points, targetsAt(truth), &lines, &world().frozen->merged()).lines_used,
            with.lines_used);
}

TEST(CeresScanMatcher, RecoversAKnownOffsetAgainstASubmap) {
  const Pose2 truth(3.0, 2.0, 0.4);
  const auto points = test::scanAt(world().caster, truth);
  ASSERT_GT(points.size(), 100u);
  const CeresScanMatcher matcher;
  auto recovers = [&](const std::shared_ptr<FrozenMap>& frozen, const Pose2& offset) {
    const Pose2 start = truth * offset;
    std::vector<MatchTarget> targets;
    for (const FrozenSubmap* s : frozen->submapsNear(start.translation(), 2)) targets.push_back({s->grid.get(), 1.0});
    const ScanMatch m = matcher.match(start, start, points, targets);
    EXPECT_NEAR(m.pose.x, truth.x, 0.01) << "offset " << offset.x << " " << offset.y << " " << offset.yaw;
    EXPECT_NEAR(m.pose.y, truth.y, 0.01);
    EXPECT_NEAR(m.pose.yaw, truth.yaw, 0.005);
  };
  // Within the default truncation's basin (0.03 m: a tracked scan starts from the odometry prediction, a few
  // millimetres off between nodes) ...
  for (const Pose2& offset : {Pose2(0.02, -0.015, 0.01), Pose2(-0.02, 0.02, -0.01), Pose2(0.0, 0.025, 0.0)})
    recovers(world().frozen, offset);
  // ... and 5-10 cm / 3 degrees off on a field truncated wider (the basin grows with it; furniture and shifted
  // walls then pull on the pose too: README).
  MatchingGridOptions wide;
  wide.truncation = 0.1;
  const auto frozen_wide = test::frozenMap(world().map, wide);
  for (const Pose2& offset : {Pose2(0.05, -0.04, 0.03), Pose2(-0.08, 0.06, -0.05), Pose2(0.0, 0.1, 0.0)})
    recovers(frozen_wide, offset);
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

TEST(LocalSubmap, RebuildsOnItsWorkerThreadWithTheSameGridALagLater) {
  // The grid rebuilt on the worker thread is taken rebuild_lag scans after its rebuild started and is the grid
  // a rebuild in the caller's thread would have made from the same scans: deterministic, whatever the timing.
  LocalSubmapOptions sync_options;
  sync_options.num_range_data = 40;
  sync_options.rebuild_every = 10;
  sync_options.rebuild_lag = 0;
  LocalSubmapOptions async_options = sync_options;
  async_options.rebuild_lag = 4;
  LocalSubmap sync(sync_options, MatchingGridOptions()), async(async_options, MatchingGridOptions());
  std::vector<std::pair<Pose2, std::vector<Eigen::Vector2d>>> scans;
  for (int i = 0; i < 30; ++i) {
    const Pose2 pose(2.0 + 0.1 * i, 2.0 + 0.02 * i, 0.3 + 0.01 * i);
    scans.emplace_back(pose, test::scanAt(world().caster, pose));
  }
  auto same = [](const MatchingGrid& a, const MatchingGrid& b) {
    if (a.width() != b.width() || a.height() != b.height()) return false;
    for (double x = 1.0; x < 6.0; x += 0.13)
      for (double y = 0.5; y < 5.0; y += 0.11)
        if (a.signedDistanceAt(Eigen::Vector2d(x, y)) != b.signedDistanceAt(Eigen::Vector2d(x, y))) return false;
    return true;
  };
  for (int i = 0; i < 30; ++i) {
    const MatchingGrid* before_sync = sync.grid();
    const MatchingGrid* before_async = async.grid();
    sync.insert(scans[i].first, scans[i].second);
    async.insert(scans[i].first, scans[i].second);
    if ((i + 1) % 10 == 0) EXPECT_NE(sync.grid(), before_sync) << "scan " << i;
    if (i + 1 < 14) EXPECT_EQ(async.grid(), nullptr) << "scan " << i;
    if (i + 1 == 14 || i + 1 == 24) {  // 4 scans after the rebuilds at 10 and 20
      ASSERT_NE(async.grid(), before_async) << "scan " << i;
      ASSERT_NE(async.grid(), nullptr);
      // The same grid as the synchronous rebuild from scans 1-10 (11-20), which that one replaced since.
      LocalSubmap reference(sync_options, MatchingGridOptions());
      for (int k = 0; k < i + 1 - 4; ++k) reference.insert(scans[k].first, scans[k].second);
      ASSERT_NE(reference.grid(), nullptr);
      EXPECT_TRUE(same(*async.grid(), *reference.grid())) << "scan " << i;
    }
  }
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

TEST(SlidingWindow, ReachesTheLeastSquaresOptimumAndItsMarginalCovariance) {
  // A turning chain with odometry, scan-to-scan edges two nodes back, three map matches and an anchor prior, all
  // slightly inconsistent; losses so wide that they are quadratic. Reference: dense Gauss-Newton with numerical
  // Jacobians of the same errors, and the inverse of its J^T Omega J.
  SlidingWindowOptions o;
  o.window_size = 20;
  o.max_num_iterations = 50;
  o.function_tolerance = 1e-15;
  o.match_loss_scale = o.scan_to_scan_loss_scale = 1e6;
  SlidingWindow w(o);
  const int n = 7;
  struct Edge {
    int a, b;  // a = -1: unary on b
    Pose2 z;
    Eigen::Matrix3d info;
  };
  std::vector<Edge> edges;
  std::vector<Pose2> odom;
  for (int i = 0; i < n; ++i) odom.push_back(i ? odom.back() * Pose2(0.4, 0.0, 0.3) : Pose2(1.0, 2.0, 0.5));
  const Eigen::Matrix3d match_info = Eigen::Vector3d(1e4, 4e3, 2e3).asDiagonal();
  Eigen::Matrix3d s2s_info;
  s2s_info << 2e4, 3e3, 0.0, 3e3, 1e4, 1e3, 0.0, 1e3, 5e4;
  for (int i = 0; i < n; ++i) {
    WindowNode node;
    node.stamp = i;
    node.odom = odom[i];
    node.pose = odom[i] * Pose2(0.01 * i, -0.005 * i, 0.002 * i);  // initial guess off the optimum
    if (i % 3 == 0) {
      const Pose2 z = odom[i] * Pose2(0.02, -0.03 + 0.01 * i, 0.01);
      node.constraints.push_back({-1, Pose2(), z, match_info});
      edges.push_back({-1, i, z, match_info});
    }
    if (i >= 2) {
      const Pose2 z = odom[i - 2].between(odom[i]) * Pose2(0.015, -0.01, 0.004);
      node.relative.push_back({2, z, s2s_info});
      edges.push_back({i - 2, i, z, s2s_info});
    }
    if (i >= 1) {
      const Pose2 z = odom[i - 1].between(odom[i]);
      edges.push_back({i - 1, i, z, w.odometryCovariance(z).inverse()});
    }
    w.add(node, nullptr);
    if (i == 0) {
      const Eigen::Matrix3d anchor = Eigen::Vector3d(1e-4, 2e-4, 1e-5).asDiagonal();
      w.setAnchorCovariance(anchor);
      edges.push_back({-1, 0, node.pose, anchor.inverse()});
    }
  }
  const Eigen::Matrix3d cov = w.optimize();

  auto error = [](const Edge& e, const Eigen::VectorXd& x) {
    const Pose2 b(x[3 * e.b], x[3 * e.b + 1], x[3 * e.b + 2]);
    const Pose2 got = e.a < 0 ? b : Pose2(x[3 * e.a], x[3 * e.a + 1], x[3 * e.a + 2]).between(b);
    return Eigen::Vector3d(got.x - e.z.x, got.y - e.z.y, normalizeAngle(got.yaw - e.z.yaw));
  };
  Eigen::VectorXd x(3 * n);
  for (int i = 0; i < n; ++i) x.segment<3>(3 * i) << odom[i].x, odom[i].y, odom[i].yaw;
  Eigen::MatrixXd h;
  for (int iteration = 0; iteration < 30; ++iteration) {
    h = Eigen::MatrixXd::Zero(3 * n, 3 * n);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(3 * n);
    for (const Edge& e : edges) {
      Eigen::MatrixXd j(3, 3 * n);
      for (int k = 0; k < 3 * n; ++k) {
        Eigen::VectorXd plus = x, minus = x;
        plus[k] += 1e-6;
        minus[k] -= 1e-6;
        j.col(k) = (error(e, plus) - error(e, minus)) / 2e-6;
      }
      h += j.transpose() * e.info * j;
      g += j.transpose() * e.info * error(e, x);
    }
    x -= h.ldlt().solve(g);
  }
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(w.nodes()[i].pose.x, x[3 * i], 1e-6) << "node " << i;
    EXPECT_NEAR(w.nodes()[i].pose.y, x[3 * i + 1], 1e-6) << "node " << i;
    EXPECT_NEAR(normalizeAngle(w.nodes()[i].pose.yaw - x[3 * i + 2]), 0.0, 1e-7) << "node " << i;
  }
  const Eigen::Matrix3d expected = h.inverse().bottomRightCorner<3, 3>();
  EXPECT_LT((cov - expected).norm(), 1e-4 * expected.norm()) << "window:\n" << cov << "\nreference:\n" << expected;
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

TEST(ScanToScanMatcher, RecoversTheRelativePoseOfTwoScansAmongFurnitureTheMapLacks) {
  // Two scans 0.3 m and 4 degrees apart in a room with furniture; the guess (odometry) is 6 cm and 2 degrees off.
  std::vector<ogm2pgbm::Disc> furniture;
  for (int k = 0; k < 12; ++k) furniture.push_back({1.0 + 0.4 * k, k % 2 ? 1.0 : 4.6, 0.15});
  std::mt19937 rng(3);
  const Pose2 a(3.0, 2.6, 0.2), b = a * Pose2(0.3, 0.05, 0.07);
  const auto pa = test::scanAt(world().caster, a, &rng, 0.01, furniture);
  const auto pb = test::scanAt(world().caster, b, &rng, 0.01, furniture);
  const ScanReference ref(pa, ScanToScanMatcherOptions{});
  const Pose2 truth = a.between(b);
  const ScanToScanMatch m = ref.match(pb, truth * Pose2(0.05, -0.03, 0.035));
  ASSERT_TRUE(m.ok);
  EXPECT_LT(truth.distanceTo(m.relative), 0.005);
  EXPECT_LT(std::abs(normalizeAngle(m.relative.yaw - truth.yaw)), 0.1 * M_PI / 180);
  EXPECT_GT(m.pairs, 100);
  EXPECT_LT(m.rms, 0.02);
  // Its information says so: a heading std well below a tenth of a degree.
  EXPECT_LT(std::sqrt(m.information.inverse()(2, 2)), 0.1 * M_PI / 180);
}

TEST(ScanToScanMatcher, IsUncertainAlongACorridorAndRefusesWhatDoesNotOverlap) {
  // Two parallel walls, 2 m apart, 20 m long: pairs constrain across the corridor and the heading, not along it.
  std::vector<Eigen::Vector2d> corridor;
  for (double x = -10.0; x <= 10.0; x += 0.05) corridor.emplace_back(x, 1.0), corridor.emplace_back(x, -1.0);
  const ScanReference ref(corridor, ScanToScanMatcherOptions{});
  const ScanToScanMatch m = ref.match(corridor, Pose2(0.02, 0.03, 0.01));
  ASSERT_TRUE(m.ok);
  EXPECT_NEAR(m.relative.y, 0.0, 1e-3);
  EXPECT_NEAR(m.relative.yaw, 0.0, 1e-4);
  EXPECT_GT(m.information(1, 1), 1e3 * std::max(1e-12, std::abs(m.information(0, 0))));
  // Nothing in common (the query 5 m beside the reference): no result.
  std::vector<Eigen::Vector2d> away;
  for (const auto& p : corridor) away.emplace_back(p.x(), p.y() + 5.0);
  EXPECT_FALSE(ref.match(away, Pose2()).ok);
  // Non-finite points are ignored, an empty scan matches nothing.
  std::vector<Eigen::Vector2d> bad = corridor;
  bad.emplace_back(std::nan(""), 1.0);
  bad.emplace_back(std::numeric_limits<double>::infinity(), 0.0);
  const ScanReference with_nan(bad, ScanToScanMatcherOptions{});
  EXPECT_EQ(with_nan.size(), corridor.size());
  EXPECT_TRUE(with_nan.match(bad, Pose2(0.0, 0.02, 0.0)).ok);
  EXPECT_FALSE(ScanReference({}, ScanToScanMatcherOptions{}).match(corridor, Pose2()).ok);
  EXPECT_FALSE(ref.match({}, Pose2()).ok);
}

TEST(ScanToScanMatcher, MatchesConsecutiveScansOfARealLaserLog) {
  // The Intel Research Lab log (CARMEN, SICK LMS: 180 beams over 180 degrees), corrected by SLAM: each FLASER
  // line holds the ranges and the corrected laser pose. Every consecutive pair is matched twice: from the
  // corrected relative pose, and from it 9 cm and 2.3 degrees off (a guess as wrong as odometry's after a turn).
  const std::string path = std::string(SHARED_DATA_DIR) + "/lidar/intel-corrected.log.gz";
  FILE* f = popen(("gzip -dc '" + path + "' 2>/dev/null").c_str(), "r");
  ASSERT_NE(f, nullptr) << path;
  struct Scan {
    std::vector<Eigen::Vector2d> points;
    Pose2 corrected;
  };
  std::vector<Scan> scans;
  char buf[16384];
  while (std::fgets(buf, sizeof(buf), f)) {
    std::istringstream in(buf);
    std::string tag;
    int n = 0;
    if (!(in >> tag) || tag != "FLASER" || !(in >> n) || n != 180) continue;
    std::vector<float> ranges(n);
    for (float& r : ranges) in >> r;
    Scan sc;
    in >> sc.corrected.x >> sc.corrected.y >> sc.corrected.yaw;
    if (!in) continue;
    // 81.83 m means no return; the SICK's useful range is under 50 m.
    sc.points = ScanPreprocessor().process(ranges, -M_PI / 2, M_PI / 180, 0.0, 50.0, Pose2());
    scans.push_back(std::move(sc));
  }
  pclose(f);
  ASSERT_GT(scans.size(), 900u) << path;
  std::vector<double> dt, dr;
  int refused = 0, pairs_both = 0, same = 0;
  for (size_t i = 0; i + 1 < scans.size(); ++i) {
    const ScanReference ref(scans[i].points, ScanToScanMatcherOptions{});
    const Pose2 truth = scans[i].corrected.between(scans[i + 1].corrected);
    const ScanToScanMatch a = ref.match(scans[i + 1].points, truth);
    const ScanToScanMatch b = ref.match(scans[i + 1].points, truth * Pose2(0.08, -0.04, 0.04));
    if (!a.ok) {
      ++refused;
      continue;
    }
    dt.push_back(truth.distanceTo(a.relative));
    dr.push_back(std::abs(normalizeAngle(a.relative.yaw - truth.yaw)));
    if (b.ok) {
      ++pairs_both;
      same += a.relative.distanceTo(b.relative) < 0.01 && std::abs(normalizeAngle(a.relative.yaw - b.relative.yaw)) < 0.2 * M_PI / 180;
    }
  }
  auto quantile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(q * (v.size() - 1))];
  };
  std::printf("%zu pairs, %d refused; vs the corrected poses: median %.2f cm / %.3f deg, p90 %.2f cm / %.3f deg; "
              "from the wrong guess the same result (1 cm, 0.2 deg) in %d of %d\n",
              scans.size() - 1, refused, 100 * quantile(dt, 0.5), quantile(dr, 0.5) * 180 / M_PI, 100 * quantile(dt, 0.9),
              quantile(dr, 0.9) * 180 / M_PI, same, pairs_both);
  EXPECT_LT(refused, static_cast<int>(scans.size() / 10));
  EXPECT_LT(quantile(dt, 0.5), 0.03);
  EXPECT_LT(quantile(dr, 0.5), 0.5 * M_PI / 180);
  EXPECT_GT(same, 0.9 * pairs_both);
}
