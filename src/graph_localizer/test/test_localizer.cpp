// The localizer pipeline on simulated runs: tracking accuracy, determinism, lost detection, relocalization.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>

#include "graph_localizer/graph_localizer.h"
#include "ogm2pgbm/motion.h"
#include "ogm2pgbm/run_simulator.h"
#include "test_world.h"

using namespace graph_localizer;

namespace {

struct SimRun {
  std::vector<Pose2> truth, odom;
  std::vector<double> stamps;
};

// A loop through both rooms at 1 m/s, scans at 40 Hz, odometry with drift: noise on every 2.5 cm step, or
// with `wheel` that noise per 0.2 m / 0.2 rad increment, spread over its steps (the bench's wheel odometry).
SimRun simulateRun(uint64_t seed, const ogm2pgbm::OdometryNoise* wheel = nullptr) {
  std::vector<Eigen::Vector2d> waypoints = {{2.0, 2.0}, {5.0, 2.0}, {5.0, 6.0}, {8.0, 6.0}, {12.0, 7.5},
                                            {12.0, 1.5}, {8.0, 1.0}, {7.0, 6.0}, {3.0, 7.0}, {5.0, 6.0},
                                            {5.0, 3.5}, {2.0, 2.5}};
  std::vector<Eigen::Vector2d> line;
  for (size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const Eigen::Vector2d a = waypoints[i], b = waypoints[i + 1];
    const int n = static_cast<int>((b - a).norm() / 0.01);
    for (int k = 0; k < n; ++k) line.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  ogm2pgbm::WaypointOptions wo;
  wo.spacing = 0.025;  // 1 m/s at 40 Hz
  wo.smoothing_window = 1.0;
  wo.max_yaw_step = 0.05;
  std::vector<ogm2pgbm::Pose2D> poses = ogm2pgbm::decimateByDistance(line, wo);
  ogm2pgbm::OdometryNoise noise;
  noise.alpha1 = 0.05;
  noise.alpha2 = 0.01;
  noise.alpha3 = 0.05;
  noise.alpha4 = 0.01;
  noise.seed = seed;
  if (wheel) noise = *wheel, noise.seed = seed;
  const auto odom = wheel ? ogm2pgbm::simulateWheelOdometry(poses, noise, 0.2, 0.2) : ogm2pgbm::simulateOdometry(poses, noise);
  SimRun r;
  for (size_t i = 0; i < poses.size(); ++i) {
    r.truth.emplace_back(poses[i].x, poses[i].y, poses[i].yaw);
    r.odom.emplace_back(odom[i].x, odom[i].y, odom[i].yaw);
    r.stamps.push_back(0.025 * i);
  }
  return r;
}

struct World {
  bim_map_server::OccupancyMap map = test::building();
  std::shared_ptr<FrozenMap> frozen = test::frozenMap(map);
  ogm2pgbm::RayCaster caster{map};
};

World& world() {
  static World w;
  return w;
}

struct Tracked {
  std::vector<Pose2> poses;
  double rmse = 0.0, max_error = 0.0, rmse_yaw = 0.0;
};

// Tracks `run` from its true start; the scans are cast in `scene` (default: the map's own building).
Tracked track(const SimRun& run, const LocalizerConfig& config, uint64_t noise_seed,
              const ogm2pgbm::RayCaster* scene = nullptr) {
  GraphLocalizer loc(world().frozen, config);
  loc.setPose(run.truth.front(), false);
  std::mt19937 rng(noise_seed);
  Tracked t;
  double se = 0.0, sy = 0.0;
  for (size_t i = 0; i < run.truth.size(); ++i) {
    const auto points = test::scanAt(scene ? *scene : world().caster, run.truth[i], &rng, 0.01);
    const LocalizerUpdate u = loc.addScan(run.stamps[i], points, run.odom[i]);
    EXPECT_TRUE(u.has_pose);
    t.poses.push_back(u.pose);
    const double e = u.pose.distanceTo(run.truth[i]);
    se += e * e;
    sy += std::pow(normalizeAngle(u.pose.yaw - run.truth[i].yaw), 2);
    t.max_error = std::max(t.max_error, e);
  }
  t.rmse = std::sqrt(se / run.truth.size());
  t.rmse_yaw = std::sqrt(sy / run.truth.size());
  return t;
}

// `scans` scans 0.1 s apart from *t on, standing at `pose` with the odometry at its origin; the last update.
LocalizerUpdate standAt(GraphLocalizer& loc, const Pose2& pose, double* t, int scans = 40) {
  LocalizerUpdate u;
  for (int i = 0; i < scans; ++i, *t += 0.1) u = loc.addScan(*t, test::scanAt(world().caster, pose), Pose2());
  return u;
}

// Starts `loc` at `pose` (no search) and stands there for `scans` scans from t = 0 on; the last update.
LocalizerUpdate startAt(GraphLocalizer& loc, const Pose2& pose, double* t, int scans = 40) {
  loc.setPose(pose, false);
  *t = 0.0;
  return standAt(loc, pose, t, scans);
}

// `count` discs of `radius` evenly on a circle of `distance` around `centre`: furniture the map does not have.
std::vector<ogm2pgbm::Disc> ringOfDiscs(const Pose2& centre, double distance, int count, double radius) {
  std::vector<ogm2pgbm::Disc> discs;
  for (int k = 0; k < count; ++k) {
    const double a = 2.0 * M_PI * k / count;
    discs.push_back({centre.x + distance * std::cos(a), centre.y + distance * std::sin(a), radius});
  }
  return discs;
}

// The building with clutter its map does not have: boxes of 0.2-0.7 m sides at any angle, about `per_m2` of
// them per square metre, each at least 0.5 m off the run's route, drawn into a copy of the map.
bim_map_server::OccupancyMap clutteredWorld(const SimRun& run, double per_m2, uint64_t seed, int* boxes) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.4, 13.6), uy(0.4, 8.6), side(0.2, 0.7), angle(0.0, M_PI);
  bim_map_server::OccupancyMap m = world().map;
  const int want = static_cast<int>(per_m2 * 13.6 * 8.6);
  *boxes = 0;
  for (int attempt = 0; attempt < 100 * want && *boxes < want; ++attempt) {
    const double cx = ux(rng), cy = uy(rng), w = side(rng), h = side(rng), a = angle(rng);
    const double reach = 0.5 * std::hypot(w, h);
    bool ok = true;
    for (size_t i = 0; ok && i < run.truth.size(); i += 4) ok = std::hypot(run.truth[i].x - cx, run.truth[i].y - cy) > reach + 0.5;
    if (!ok) continue;
    const double c = std::cos(a), s = std::sin(a);
    for (double y = cy - reach; y <= cy + reach; y += 0.025)
      for (double x = cx - reach; x <= cx + reach; x += 0.025) {
        const double u = c * (x - cx) + s * (y - cy), v = -s * (x - cx) + c * (y - cy);
        int gx, gy;
        if (std::abs(u) <= 0.5 * w && std::abs(v) <= 0.5 * h && m.worldToCell(x, y, &gx, &gy) &&
            m.at(gx, gy) == bim_map_server::kFree)
          m.at(gx, gy) = bim_map_server::kOccupied;
      }
    ++*boxes;
  }
  return m;
}

}  // namespace

TEST(SlowAverage, StartsAsThePlainMeanSoTheFirstSampleDoesNotDominate) {
  // The line monitor's case: the first node after an initialization sees 10 lines near walls, the next 50
  // nodes (2 s at 25 Hz) 4 each; a 4 s average judged then must say about 4, not the 7.7 of an exponential
  // average that the first sample started.
  SlowAverage a;
  a.add(0.0, 10.0, 4.0);
  EXPECT_DOUBLE_EQ(a.value, 10.0);
  for (int k = 1; k <= 50; ++k) a.add(0.04 * k, 4.0, 4.0);
  EXPECT_NEAR(a.value, (10.0 + 50 * 4.0) / 51, 1e-9);
  EXPECT_DOUBLE_EQ(a.first, 0.0);
  // Later it forgets at its time constant: a step from 4 to 0 held for one time constant leaves 4 / e.
  for (int k = 0; k < 2000; ++k) a.add(2.0 + 0.04 * k, 4.0, 4.0);
  const double t0 = a.stamp;
  for (int k = 1; k <= 100; ++k) a.add(t0 + 0.04 * k, 0.0, 4.0);
  EXPECT_NEAR(a.value, 4.0 * std::exp(-1.0), 1e-3);
}

TEST(GraphLocalizer, TracksASimulatedRunWithinTwoCentimetres) {
  const SimRun run = simulateRun(7);
  ASSERT_GT(run.truth.size(), 1000u);
  const Tracked t = track(run, LocalizerConfig{}, 3);
  // Odometry alone drifts by decimetres over this run; the localizer stays on the walls.
  double odom_final = (run.truth.front() * run.odom.front().between(run.odom.back())).distanceTo(run.truth.back());
  std::printf("tracking RMSE %.2f cm (max %.2f cm), yaw RMSE %.3f deg; odometry end error %.1f cm\n", 100 * t.rmse,
              100 * t.max_error, t.rmse_yaw * 180 / M_PI, 100 * odom_final);
  EXPECT_GT(odom_final, 0.05);
  EXPECT_LT(t.rmse, 0.02);
  EXPECT_LT(t.max_error, 0.08);
  EXPECT_LT(t.rmse_yaw, 0.3 * M_PI / 180);
}

TEST(GraphLocalizer, IsDeterministicForTheSameInput) {
  const SimRun run = simulateRun(11);
  SimRun shorter = run;
  shorter.truth.resize(400);
  shorter.odom.resize(400);
  shorter.stamps.resize(400);
  const Tracked a = track(shorter, LocalizerConfig{}, 5);
  const Tracked b = track(shorter, LocalizerConfig{}, 5);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    ASSERT_EQ(a.poses[i].x, b.poses[i].x) << i;
    ASSERT_EQ(a.poses[i].y, b.poses[i].y) << i;
    ASSERT_EQ(a.poses[i].yaw, b.poses[i].yaw) << i;
  }
}

TEST(GraphLocalizer, LocalizesGloballyWithoutAnInitialPose) {
  GraphLocalizer loc(world().frozen, LocalizerConfig{});
  loc.startGlobalLocalization();
  const Pose2 truth(10.5, 6.0, -2.5);
  LocalizerUpdate u;
  for (int i = 0; i < 5 && loc.state() != LocalizerState::kTracking; ++i)
    u = loc.addScan(1.0 * i, test::scanAt(world().caster, truth), Pose2());
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  EXPECT_LT(u.pose.distanceTo(truth), 0.03);
}

TEST(GraphLocalizer, ReportsLostAfterAKidnappingAndRelocalizes) {
  LocalizerConfig config;
  config.lost_global_after = 2.0;
  GraphLocalizer loc(world().frozen, config);
  const Pose2 start(3.0, 2.0, 0.4);
  double t = 0.0;
  startAt(loc, start, &t, 20);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  // Carried to the other room: odometry says it did not move.
  const Pose2 elsewhere(11.0, 6.5, -1.0);
  bool lost = false;
  LocalizerUpdate u;
  for (int i = 0; i < 200 && !(lost && loc.state() == LocalizerState::kTracking); ++i, t += 0.1) {
    u = loc.addScan(t, test::scanAt(world().caster, elsewhere), Pose2());
    lost |= loc.state() == LocalizerState::kLost;
  }
  EXPECT_TRUE(lost);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  EXPECT_LT(u.pose.distanceTo(elsewhere), 0.05);
  EXPECT_EQ(u.event, "relocalized");
  EXPECT_NE(u.detail.find("confirmed over"), std::string::npos) << u.detail;
}

// Kidnapped to `first` until a search proposes it, then on to `second` (odometry says it never moved): the
// events seen, and the last update.
struct TwoKidnaps {
  std::vector<LocalizerUpdate> events;
  LocalizerUpdate last;
};
TwoKidnaps kidnapTwice(const LocalizerConfig& config, const Pose2& first, const Pose2& second) {
  GraphLocalizer loc(world().frozen, config);
  double t = 0.0;
  startAt(loc, Pose2(3.0, 2.0, 0.4), &t, 20);
  EXPECT_EQ(loc.state(), LocalizerState::kTracking);
  TwoKidnaps k;
  bool moved_on = false;
  for (int i = 0; i < 300; ++i, t += 0.1) {
    k.last = loc.addScan(t, test::scanAt(world().caster, moved_on ? second : first), Pose2());
    if (!k.last.event.empty()) k.events.push_back(k.last);
    if (k.last.event == "relocalization candidate" || k.last.event == "relocalized") moved_on = true;
    if (moved_on && loc.state() == LocalizerState::kTracking && k.last.pose.distanceTo(second) < 0.05) break;
  }
  return k;
}

TEST(GraphLocalizer, ARelocalizationIsTakenOnlyOnceTheNextScansConfirmIt) {
  // Carried off twice: a search proposes the first place, but the robot is at the second one by the next scan.
  // A pose that one view supports and the next contradicts is not taken; the second place is, once confirmed.
  LocalizerConfig config;
  config.lost_global_after = 2.0;
  const Pose2 first(11.0, 6.5, -1.0), second(3.0, 7.2, -0.5);
  const TwoKidnaps k = kidnapTwice(config, first, second);
  bool proposed = false, rejected = false;
  for (const LocalizerUpdate& e : k.events) {
    proposed |= e.event == "relocalization candidate" && e.pose.distanceTo(first) > 0.5;  // still the tracked pose
    rejected |= e.event == "candidate rejected";
    if (e.event == "relocalized") {
      EXPECT_GT(e.pose.distanceTo(first), 0.5) << e.detail;
      EXPECT_NE(e.detail.find("confirmed over"), std::string::npos) << e.detail;
    }
  }
  EXPECT_TRUE(proposed);
  EXPECT_TRUE(rejected);
  EXPECT_EQ(k.last.state, LocalizerState::kTracking);
  EXPECT_LT(k.last.pose.distanceTo(second), 0.05);
  // Taken at once (relocalization_confirm_time 0), the first place is tracked until the scans contradict it.
  config.relocalization_confirm_time = 0.0;
  const TwoKidnaps at_once = kidnapTwice(config, first, second);
  const bool took_first = std::any_of(at_once.events.begin(), at_once.events.end(), [&](const LocalizerUpdate& e) {
    return e.event == "relocalized" && e.pose.distanceTo(first) < 0.05;
  });
  EXPECT_TRUE(took_first);
}

TEST(GraphLocalizer, ABoxOfClutterThatFitsARoomElsewhereDoesNotMoveAPoseItDoesNotContradict) {
  // Boxed in by clutter shaped like the left room's upper part (3.8 x 3.1 m inside): the scan sees only the
  // box, which fits that part of the map (three of its walls) far better than anything fits at the true pose,
  // and puts nothing behind the right room's walls. Lost (the score stays low), but no search may take the
  // box for the room (the duplex's S3-2 was so relocalized 5 m and 90 degrees off).
  LocalizerConfig config;
  config.lost_timeout_unexplained = 2.0;
  config.lost_global_after = 1.0;
  GraphLocalizer loc(world().frozen, config);
  const Pose2 pose(9.9, 6.5, 0.4);
  double t = 0.0;
  startAt(loc, pose, &t);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  bim_map_server::OccupancyMap boxed = world().map;
  for (double y = 4.8; y < 8.3; y += 0.025)
    for (double x = 7.8; x < 12.0; x += 0.025) {
      const bool inside = x > 8.0 && x < 11.8 && y > 5.0 && y < 8.1;
      int gx, gy;
      if (!inside && boxed.worldToCell(x, y, &gx, &gy)) boxed.at(gx, gy) = bim_map_server::kOccupied;
    }
  const ogm2pgbm::RayCaster caster(boxed);
  bool lost = false;
  for (int i = 0; i < 150; ++i, t += 0.1) {
    const LocalizerUpdate u = loc.addScan(t, test::scanAt(caster, pose), Pose2());
    lost |= loc.state() == LocalizerState::kLost;
    EXPECT_NE(u.event, "relocalized") << "at t = " << t << ": " << u.detail;
    EXPECT_LT(u.pose.distanceTo(pose), 0.1) << "at t = " << t;
    EXPECT_LT(u.violation, config.max_violation_fraction) << "at t = " << t;
  }
  EXPECT_TRUE(lost);
}

TEST(GraphLocalizer, APoseGivenForAnEarlierStampIsCarriedToTheScanByOdometry) {
  // GMCL's hand-off is the pose of a scan GMCL processed; it reaches the graph localizer some scans later, the
  // robot driving on at 1 m/s. With the odometry pose at the hand-off's stamp, the pose is carried to the next
  // scan; taken as the next scan's pose it is 0.3 m behind (search off, so that only the carrying can help).
  const Pose2 given(3.0, 2.5, 0.0);                  // true pose at the hand-off's stamp
  const Pose2 odom_origin(-7.0, 4.0, 1.1);          // an odometry frame unrelated to the map
  const auto odomAfter = [&](double dx) { return odom_origin * Pose2(dx, 0.0, 0.0); };
  double error[2];
  for (const bool carried : {true, false}) {
    GraphLocalizer loc(world().frozen, LocalizerConfig{});
    loc.setPose(given, false, true, carried ? std::optional<Pose2>(odomAfter(0.0)) : std::nullopt);
    LocalizerUpdate u;
    double t = 0.3;
    for (double dx = 0.3; dx < 0.65; dx += 0.025, t += 0.025) {
      const Pose2 truth = given * Pose2(dx, 0.0, 0.0);
      u = loc.addScan(t, test::scanAt(world().caster, truth), odomAfter(dx));
      if (u.has_pose) error[carried ? 0 : 1] = u.pose.distanceTo(truth);
    }
    ASSERT_TRUE(u.has_pose);
  }
  std::printf("0.3 m after the given pose's stamp: error %.1f cm carried by odometry, %.1f cm taken as is\n",
              100 * error[0], 100 * error[1]);
  EXPECT_LT(error[0], 0.02);
}

TEST(GraphLocalizer, TakesTheUsersPoseWhereClutterHidesEveryWallButNotAHandOffThere) {
  // Boxed in: every beam ends on furniture, nothing scores. The user's pose (initial_pose_*, /initialpose) is
  // taken after initial_search_timeout as long as the scan does not contradict it (the crane hall's S3 never
  // started tracking); GMCL's hand-off, which may be a look-alike, needs the map to confirm it.
  const Pose2 pose(3.0, 2.5, 0.3);
  const std::vector<ogm2pgbm::Disc> furniture = ringOfDiscs(pose, 0.7, 40, 0.1);
  for (const bool trusted : {true, false}) {
    LocalizerConfig config;
    GraphLocalizer loc(world().frozen, config);
    loc.setPose(pose, true, trusted);
    double t = 0.0;
    LocalizerUpdate u;
    for (int i = 0; i < 30; ++i, t += 0.1) u = loc.addScan(t, test::scanAt(world().caster, pose, nullptr, 0.0, furniture), Pose2());
    EXPECT_LT(u.score, config.lost_score) << "trusted " << trusted;
    if (trusted) {
      ASSERT_EQ(loc.state(), LocalizerState::kTracking);
      EXPECT_LT(u.pose.distanceTo(pose), 0.05);
    } else {
      EXPECT_EQ(loc.state(), LocalizerState::kInitializing);
    }
  }
}

TEST(GraphLocalizer, StaysTrackingWhenFurnitureHidesTheWalls) {
  // Furniture around the robot (not in the map) hides most walls for 6 s: the score collapses, but no point
  // lies behind a wall, so the pose is not contradicted and the localizer keeps tracking (it used to report
  // LOST after lost_timeout, waking GMCL in every furnished room of the bench's scenario 2).
  LocalizerConfig config;
  GraphLocalizer loc(world().frozen, config);
  const Pose2 pose(3.0, 2.5, 0.3);
  double t = 0.0;
  LocalizerUpdate u = startAt(loc, pose, &t);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  const double open_score = u.score;
  const std::vector<ogm2pgbm::Disc> furniture = ringOfDiscs(pose, 0.9, 16, 0.17);
  double worst_score = 1.0;
  for (int i = 0; i < 60; ++i, t += 0.1) {
    u = loc.addScan(t, test::scanAt(world().caster, pose, nullptr, 0.0, furniture), Pose2());
    worst_score = std::min(worst_score, u.score);
    EXPECT_EQ(loc.state(), LocalizerState::kTracking) << "at t = " << t << ", score " << u.score;
    EXPECT_LT(u.violation, config.lost_min_violation);
  }
  EXPECT_LT(worst_score, config.lost_score_relative * open_score);  // the score alone would have read as lost
  EXPECT_LT(u.pose.distanceTo(pose), 0.05);
}

TEST(GraphLocalizer, ALowScoreWithoutContradictionIsLostAfterTheUnexplainedTimeout) {
  LocalizerConfig config;
  config.lost_timeout_unexplained = 3.0;
  GraphLocalizer loc(world().frozen, config);
  const Pose2 pose(3.0, 2.5, 0.3);
  double t = 0.0;
  startAt(loc, pose, &t);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  // Boxed in: every beam ends on furniture.
  const std::vector<ogm2pgbm::Disc> furniture = ringOfDiscs(pose, 0.7, 40, 0.1);
  double lost_at = -1.0;
  for (int i = 0; i < 60 && lost_at < 0.0; ++i, t += 0.1) {
    loc.addScan(t, test::scanAt(world().caster, pose, nullptr, 0.0, furniture), Pose2());
    if (loc.state() == LocalizerState::kLost) lost_at = t - 4.0;
  }
  ASSERT_GE(lost_at, 0.0) << "never reported lost";
  EXPECT_GT(lost_at, config.lost_timeout_unexplained - 0.2);
  EXPECT_LT(lost_at, config.lost_timeout_unexplained + 1.0);
}

TEST(GraphLocalizer, AnOdometryJumpPutsTheScanBehindWallsAndReadsAsLost) {
  // Standing still, the odometry jumps by 0.5 m / 0.25 rad: the scan at the jumped pose passes through walls
  // (with the matcher's saturating signed distance this was measured as 0 % behind walls: the pose-graph map's
  // grid ends at the walls' first row).
  LocalizerConfig config;
  GraphLocalizer loc(world().frozen, config);
  const Pose2 pose(4.0, 3.0, 0.3);
  double t = 0.0;
  startAt(loc, pose, &t);
  ASSERT_EQ(loc.state(), LocalizerState::kTracking);
  double max_violation = 0.0, lost_at = -1.0;
  for (int i = 0; i < 60 && lost_at < 0.0; ++i, t += 0.1) {
    const LocalizerUpdate u = loc.addScan(t, test::scanAt(world().caster, pose), Pose2(0.4, -0.3, 0.25));
    if (u.new_node && u.pose.distanceTo(pose) > 0.2) max_violation = std::max(max_violation, u.violation);
    if (loc.state() == LocalizerState::kLost) lost_at = t - 4.0;
  }
  EXPECT_GT(max_violation, 0.1);
  ASSERT_GE(lost_at, 0.0) << "never reported lost";
  EXPECT_LT(lost_at, config.lost_timeout + 1.5);
}

TEST(GraphLocalizer, AScanThatStaysBehindWallsOrCrossesThemIsLostWhateverTheScore) {
  // The odometry jump again (0.5 m, 14 deg), with a score that never reads as low (a look-alike pose in clutter
  // keeps a typical score): only the share of the scan behind walls (its average reaching lost_violation) or
  // the scan lines crossing the map's walls (their agreement falling below lost_line_agreement) say lost,
  // within a few of the averages' time constants. Back on the truth by the local search, it tracks again.
  std::string why;  // the lost event's detail
  auto run = [&why](double lost_violation, double lost_line_agreement, double* lost_at, Pose2* last) {
    LocalizerConfig config;
    config.lost_score = 0.0;
    config.lost_score_relative = 0.0;
    config.lost_violation = lost_violation;
    config.lost_line_agreement = lost_line_agreement;
    GraphLocalizer loc(world().frozen, config);
    const Pose2 pose(4.0, 3.0, 0.3);
    double t = 0.0;
    startAt(loc, pose, &t);
    EXPECT_EQ(loc.state(), LocalizerState::kTracking);
    EXPECT_GT(loc.last().line_agreement, 0.8);
    *lost_at = -1.0;
    for (int i = 0; i < 200; ++i, t += 0.1) {
      const LocalizerUpdate u = loc.addScan(t, test::scanAt(world().caster, pose), Pose2(0.4, -0.3, 0.25));
      if (loc.state() == LocalizerState::kLost && *lost_at < 0.0) *lost_at = t - 4.0, why = u.detail;
      *last = u.pose;
      if (*lost_at >= 0.0 && loc.state() == LocalizerState::kTracking) return loc.state();
    }
    return loc.state();
  };
  const LocalizerConfig defaults;
  double lost_at = -1.0;
  Pose2 last;
  EXPECT_EQ(run(0.0, 0.0, &lost_at, &last), LocalizerState::kTracking);
  EXPECT_LT(lost_at, 0.0) << "lost without the violation and line rules at " << lost_at;
  EXPECT_GT(last.distanceTo(Pose2(4.0, 3.0, 0.3)), 0.2);  // following the jumped odometry
  EXPECT_EQ(run(defaults.lost_violation, 0.0, &lost_at, &last), LocalizerState::kTracking);
  ASSERT_GE(lost_at, 0.0) << "never reported lost by the violation";
  EXPECT_NE(why.find("behind the map's walls (average)"), std::string::npos) << why;
  EXPECT_LT(lost_at, 3.0 * defaults.lost_violation_time_constant);
  EXPECT_LT(last.distanceTo(Pose2(4.0, 3.0, 0.3)), 0.05);
  EXPECT_EQ(run(0.0, defaults.lost_line_agreement, &lost_at, &last), LocalizerState::kTracking);
  ASSERT_GE(lost_at, 0.0) << "never reported lost by the lines";
  EXPECT_NE(why.find("lines cross the map's walls"), std::string::npos) << why;
  EXPECT_LT(lost_at, 3.0 * defaults.lost_line_time_constant);
  EXPECT_LT(last.distanceTo(Pose2(4.0, 3.0, 0.3)), 0.05);
}

TEST(GraphLocalizer, ViolationCountsBeamsThroughWallsAndPosesOutsideTheMap) {
  // At the true pose nothing is behind a wall; 0.5 m / 15 deg off, the scan passes through walls; a pose outside
  // the building (facing away: none of its beams crosses a wall) is impossible as a whole.
  GraphLocalizer loc(world().frozen, LocalizerConfig{});
  const Pose2 truth(3.0, 2.5, 0.3);
  const auto points = test::scanAt(world().caster, truth);
  EXPECT_LT(loc.violationFraction(truth, points), 0.01);
  EXPECT_GT(loc.violationFraction(truth * Pose2(0.5, 0.0, 0.26), points), 0.1);
  EXPECT_EQ(loc.violationFraction(Pose2(-2.0, 4.0, M_PI), points), 1.0);
}

TEST(GraphLocalizer, ScanToScanEdgesHoldTheHeadingWhereClutterHidesTheWalls) {
  // The loop through both rooms with clutter everywhere off the route, and odometry whose heading drifts: with
  // scan-to-scan edges (the clutter is static, so two scans a moment apart agree on it) the window's nodes
  // share the few walls any of them sees; with odometry edges alone each node has its own few. The bench's
  // odometry noise: its heading drifts by degrees per metre.
  ogm2pgbm::OdometryNoise bench;
  bench.alpha1 = 0.03, bench.alpha2 = 0.0006, bench.alpha3 = 0.02, bench.alpha4 = 0.002;
  const SimRun run = simulateRun(5, &bench);
  int boxes = 0;
  const bim_map_server::OccupancyMap scene = clutteredWorld(run, 2.0, 9, &boxes);
  ASSERT_GT(boxes, 40);
  const ogm2pgbm::RayCaster caster(scene);
  LocalizerConfig off;
  off.scan_to_scan_matches = 0;
  const Tracked with = track(run, LocalizerConfig{}, 4, &caster);
  const Tracked without = track(run, off, 4, &caster);
  std::printf("%d boxes: yaw RMSE %.3f deg with scan-to-scan edges, %.3f deg without; RMSE %.2f / %.2f cm\n",
              boxes, with.rmse_yaw * 180 / M_PI, without.rmse_yaw * 180 / M_PI, 100 * with.rmse,
              100 * without.rmse);
  EXPECT_LT(with.rmse_yaw, 0.75 * without.rmse_yaw);
  EXPECT_LT(with.rmse_yaw, 0.3 * M_PI / 180);
  EXPECT_LT(with.rmse, 0.03);
}

namespace {

// A straight drive at `speed` along +x from `start` for `duration` s, scans at 40 Hz, with the bench's wheel
// odometry (its alphas, per 0.2 m increment).
SimRun driveStraight(const Pose2& start, double speed, double duration, uint64_t seed) {
  std::vector<ogm2pgbm::Pose2D> poses;
  for (double t = 0.0; t <= duration + 1e-9; t += 0.025) {
    const Pose2 p = start * Pose2(speed * t, 0.0, 0.0);
    poses.push_back({p.x, p.y, p.yaw});
  }
  ogm2pgbm::OdometryNoise noise;
  noise.alpha1 = 0.03, noise.alpha2 = 0.0006, noise.alpha3 = 0.02, noise.alpha4 = 0.002, noise.seed = seed;
  const auto odom = ogm2pgbm::simulateWheelOdometry(poses, noise, 0.2, 0.2);
  SimRun r;
  for (size_t i = 0; i < poses.size(); ++i) {
    r.truth.emplace_back(poses[i].x, poses[i].y, poses[i].yaw);
    r.odom.emplace_back(odom[i].x, odom[i].y, odom[i].yaw);
    r.stamps.push_back(0.025 * i);
  }
  return r;
}

// A 60 m corridor, 2.2 m wide, with a 1 m door every 6 m on both sides (into shallow niches): periodic.
bim_map_server::OccupancyMap corridorWithDoors() {
  bim_map_server::OccupancyMap m(1240, 120, 0.05, -1.0, -1.0, bim_map_server::kUnknown);
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      const double wx = -1.0 + (x + 0.5) * 0.05, wy = -1.0 + (y + 0.5) * 0.05;
      const bool in_corridor = wx > 0.0 && wx < 60.0 && wy > 0.0 && wy < 2.2;
      const double u = std::fmod(wx, 6.0);
      const bool door = wx > 0.0 && wx < 60.0 && u > 2.5 && u < 3.5 && ((wy >= 2.2 && wy < 3.2) || (wy <= 0.0 && wy > -0.8));
      const bool wall = wx > -0.2 && wx < 60.2 && wy > -1.0 && wy < 3.4;
      m.at(x, y) = in_corridor || door ? bim_map_server::kFree : wall ? bim_map_server::kOccupied : bim_map_server::kUnknown;
    }
  return m;
}

}  // namespace

TEST(GraphLocalizer, AlongACorridorWithPeriodicDoorsItFollowsOdometryAndKnowsIt) {
  // Along the axis the scans repeat every 6 m and say little: the estimate must not jump there (beyond what
  // odometry drifts), its reported uncertainty must be larger along the axis than across, and it must contain
  // the error.
  const bim_map_server::OccupancyMap map = corridorWithDoors();
  const auto frozen = test::frozenMap(map);
  const ogm2pgbm::RayCaster caster(map);
  const SimRun run = driveStraight(Pose2(2.0, 1.1, 0.0), 1.0, 50.0, 17);
  LocalizerConfig cfg;
  GraphLocalizer loc(frozen, cfg);
  loc.setPose(run.truth.front(), false);
  std::mt19937 rng(5);
  double worst_step = 0.0, worst_across = 0.0, previous_along = 0.0;
  int inside = 0, counted = 0, along_wider = 0;
  std::vector<double> ratio;
  for (size_t i = 0; i < run.truth.size(); ++i) {
    const LocalizerUpdate u = loc.addScan(run.stamps[i], test::scanAt(caster, run.truth[i], &rng, 0.01), run.odom[i]);
    ASSERT_EQ(u.state, LocalizerState::kTracking) << "t = " << run.stamps[i];
    const double along = u.pose.x - run.truth[i].x, across = u.pose.y - run.truth[i].y;
    if (i > 0) worst_step = std::max(worst_step, std::abs(along - previous_along));
    previous_along = along;
    worst_across = std::max(worst_across, std::abs(across));
    if (run.stamps[i] < 2.0) continue;
    ++counted;
    along_wider += u.covariance(0, 0) > 2.0 * u.covariance(1, 1);
    ratio.push_back(u.covariance(0, 0) / u.covariance(1, 1));
    const Eigen::Vector2d e(along, across);
    inside += e.dot(u.covariance.topLeftCorner<2, 2>().inverse() * e) <= 5.991;
  }
  // Odometry drifts about 2 % along the track (1 m over 50 m); from scan to scan (25 ms) it moves millimetres.
  std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
  const double median_ratio = ratio[ratio.size() / 2];
  std::printf("corridor: worst step along the axis %.1f cm, worst across %.1f cm, variance along / across median %.1f, "
              "more than twice in %.0f %%, error inside the 95 %% ellipse %.0f %%\n", 100 * worst_step,
              100 * worst_across, median_ratio, 100.0 * along_wider / counted, 100.0 * inside / counted);
  EXPECT_LT(worst_step, 0.05);
  EXPECT_LT(worst_across, 0.03);
  EXPECT_GT(median_ratio, 4.0);
  EXPECT_GT(along_wider, 0.8 * counted);
  EXPECT_GT(inside, 0.9 * counted);
}

namespace {

// Six identical rooms (4 x 4 m, a 1 m door to a corridor at the same place in each) in a row.
bim_map_server::OccupancyMap identicalRooms() {
  bim_map_server::OccupancyMap m(560, 200, 0.05, -1.0, -1.0, bim_map_server::kUnknown);
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      const double wx = -1.0 + (x + 0.5) * 0.05, wy = -1.0 + (y + 0.5) * 0.05;
      const bool outline = wx > -0.2 && wx < 24.4 && wy > -0.2 && wy < 6.8;
      const double u = std::fmod(wx + 1.0, 4.1) - 1.0;  // position in a room's module, rooms 4 m + 0.1 m wall
      const bool room = wx > 0.0 && wx < 24.5 && wy > 0.0 && wy < 4.0 && u > 0.0 && u < 4.0;
      const bool door = wx > 0.0 && wx < 24.5 && u > 1.5 && u < 2.5 && wy >= 4.0 && wy < 4.1;
      const bool corridor = wx > 0.0 && wx < 24.4 && wy >= 4.1 && wy < 6.6;
      m.at(x, y) = room || door || corridor ? bim_map_server::kFree : outline ? bim_map_server::kOccupied : bim_map_server::kUnknown;
    }
  return m;
}

}  // namespace

TEST(GraphLocalizer, InIdenticalRoomsStartedOffItConvergesOrSaysLostNeverTracksConfidentlyOff) {
  const bim_map_server::OccupancyMap map = identicalRooms();
  const auto frozen = test::frozenMap(map);
  const ogm2pgbm::RayCaster caster(map);
  for (const Pose2& offset : {Pose2(0.2, 0.0, 0.0), Pose2(0.0, -0.2, 0.0), Pose2(0.14, 0.14, 0.05)}) {
    // In the third room, driving to and fro; started 20 cm off (a given initial pose, searched around).
    const SimRun run = driveStraight(Pose2(8.8, 1.0, 0.6), 0.5, 8.0, 3);
    GraphLocalizer loc(frozen, LocalizerConfig{});
    loc.setPose(run.truth.front() * offset, true);
    std::mt19937 rng(9);
    bool fine_at_5s = false;
    for (size_t i = 0; i < run.truth.size(); ++i) {
      const LocalizerUpdate u = loc.addScan(run.stamps[i], test::scanAt(caster, run.truth[i], &rng, 0.01), run.odom[i]);
      const double e = u.pose.distanceTo(run.truth[i]);
      const bool tracking = u.state == LocalizerState::kTracking && u.has_pose;
      const Eigen::Matrix2d cxy = u.covariance.topLeftCorner<2, 2>();
      const double sigma = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cxy).eigenvalues().maxCoeff());
      if (run.stamps[i] >= 5.0 && !fine_at_5s) {
        fine_at_5s = true;
        EXPECT_TRUE(!tracking || e < 0.05) << "offset " << offset.x << " " << offset.y << ": tracking " << e << " m off at 5 s";
      }
      if (run.stamps[i] >= 5.0 && tracking) {
        EXPECT_FALSE(e > 0.1 && sigma < 0.02) << "confidently wrong at t = " << run.stamps[i] << ": " << e << " m off, sigma " << sigma;
      }
    }
  }
}
