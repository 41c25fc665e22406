#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "ogm2pgbm/run_simulator.h"

using bim_map_server::OccupancyMap;
using namespace ogm2pgbm;

namespace {

// A 12 m x 8 m hall at 0.05 m: border walls and a 1 m pillar, free elsewhere.
OccupancyMap hall() {
  OccupancyMap m(240, 160, 0.05, -1.0, -2.0, bim_map_server::kFree);
  for (int x = 0; x < m.width; ++x) m.at(x, 0) = m.at(x, m.height - 1) = bim_map_server::kOccupied;
  for (int y = 0; y < m.height; ++y) m.at(0, y) = m.at(m.width - 1, y) = bim_map_server::kOccupied;
  for (int y = 100; y < 120; ++y)
    for (int x = 150; x < 170; ++x) m.at(x, y) = bim_map_server::kOccupied;
  return m;
}

// Constant velocities v [m/s], w [rad/s] from `start` for `duration` s, sampled at 100 Hz.
TimedTrajectory drive(Pose2D start, double v, double w, double duration) {
  std::vector<TimedPose> s;
  Pose2D p = start;
  const double dt = 0.01;
  for (int i = 0; i * dt <= duration + 1e-9; ++i) {
    s.push_back({i * dt, p});
    p.x += v * dt * std::cos(p.yaw + 0.5 * w * dt);
    p.y += v * dt * std::sin(p.yaw + 0.5 * w * dt);
    p.yaw = std::remainder(p.yaw + w * dt, 2 * M_PI);
  }
  return TimedTrajectory(s);
}

// The base poses at the odometry's 50 Hz ticks.
std::vector<Pose2D> ticks(const TimedTrajectory& traj) {
  std::vector<Pose2D> out;
  for (int k = 0; k * 0.02 <= traj.endTime() + 1e-9; ++k) out.push_back(traj.at(k * 0.02));
  return out;
}

double stddev(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double s = 0.0;
  for (double x : v) s += (x - mean) * (x - mean);
  return std::sqrt(s / (v.size() - 1));
}

}  // namespace

TEST(TimedTrajectory, InterpolatesHeadingAlongTheShorterArc) {
  const TimedTrajectory t({{0.0, {0.0, 0.0, 3.0}}, {1.0, {1.0, 2.0, -3.0}}});
  const Pose2D p = t.at(0.5);
  EXPECT_NEAR(p.x, 0.5, 1e-12);
  EXPECT_NEAR(p.y, 1.0, 1e-12);
  EXPECT_NEAR(std::abs(p.yaw), M_PI, 1e-9);  // through +-pi, not through 0
  EXPECT_NEAR(t.at(-5.0).x, 0.0, 1e-12);
  EXPECT_NEAR(t.at(5.0).y, 2.0, 1e-12);
}

TEST(TimedTrajectory, RejectsTimesThatDoNotIncrease) {
  EXPECT_THROW(TimedTrajectory({{0.0, {}}, {0.0, {}}}), std::invalid_argument);
  EXPECT_THROW(TimedTrajectory({}), std::invalid_argument);
}

TEST(RunSimulator, StampsScansOnTheLasersScheduleAndTruthAtEveryTick) {
  const OccupancyMap m = hall();
  RunSimulatorConfig c;
  const SimulatedRun run = RunSimulator(m, c).simulate(drive({1.0, 1.0, 0.0}, 0.5, 0.0, 4.0));
  ASSERT_EQ(run.scan_times.size(), 160u);  // 40 Hz from 0.005 s to 4 s
  ASSERT_EQ(run.odom_times.size(), 201u);  // 50 Hz from 0 to 4 s
  for (size_t i = 0; i < run.scan_times.size(); ++i) EXPECT_NEAR(run.scan_times[i], 0.005 + i * 0.025, 1e-9);
  for (size_t i = 0; i < run.odom_times.size(); ++i) EXPECT_NEAR(run.odom_times[i], i * 0.02, 1e-9);
  for (double t : run.scan_times)
    EXPECT_TRUE(std::any_of(run.truth_times.begin(), run.truth_times.end(), [&](double g) { return std::abs(g - t) < 1e-9; }));
  for (double t : run.odom_times)
    EXPECT_TRUE(std::any_of(run.truth_times.begin(), run.truth_times.end(), [&](double g) { return std::abs(g - t) < 1e-9; }));
  EXPECT_TRUE(std::is_sorted(run.truth_times.begin(), run.truth_times.end()));
  for (const auto& s : run.scans) EXPECT_EQ(s.size(), 1081u);
}

TEST(RunSimulator, NoiseFreeScansAreRayCastFromTheTrueLaserPoseIncludingPeople) {
  const OccupancyMap m = hall();
  RunSimulatorConfig c;
  c.noise_free = true;
  c.laser_x = 0.2;
  const TimedTrajectory traj = drive({1.0, 1.0, 0.3}, 0.8, 0.2, 3.0);
  PersonTrack person;
  person.radius = 0.25;
  person.t = {0.0, 3.0};
  person.x = {4.0, 4.0};
  person.y = {0.5, 3.5};
  const SimulatedRun run = RunSimulator(m, c).simulate(traj, {person});
  const RayCaster caster(m);
  size_t person_hits = 0;
  for (size_t i = 0; i < run.scan_times.size(); ++i) {
    const Pose2D b = traj.at(run.scan_times[i]);
    const double lx = b.x + 0.2 * std::cos(b.yaw), ly = b.y + 0.2 * std::sin(b.yaw);
    const double py = 0.5 + run.scan_times[i];
    const auto rays = caster.scan(lx, ly, b.yaw, c.laser, {{4.0, py, 0.25}});
    const auto walls = caster.scan(lx, ly, b.yaw, c.laser);
    ASSERT_EQ(run.scans[i].size(), rays.size());
    for (size_t k = 0; k < rays.size(); ++k) {
      const bool valid = rays[k].hit() && rays[k].range >= c.laser.range_min && rays[k].range <= c.laser.range_max;
      const double expected = valid ? rays[k].range : INFINITY;
      if (std::isinf(expected)) {
        EXPECT_TRUE(std::isinf(run.scans[i][k])) << "scan " << i << " beam " << k;
      } else {
        EXPECT_NEAR(run.scans[i][k], expected, 1e-5) << "scan " << i << " beam " << k;
      }
      if (rays[k].range < walls[k].range - 1e-6) ++person_hits;
    }
  }
  EXPECT_GT(person_hits, 100u);  // the person did occlude the walls
}

TEST(RunSimulator, RangeNoiseHasTheConfiguredSpread) {
  const OccupancyMap m = hall();
  RunSimulatorConfig exact, noisy;
  exact.noise_free = true;
  noisy.range_noise = 0.02;
  noisy.seed = 7;
  const TimedTrajectory traj = drive({2.0, 1.0, 0.0}, 0.0, 0.0, 1.0);
  const SimulatedRun a = RunSimulator(m, exact).simulate(traj);
  const SimulatedRun b = RunSimulator(m, noisy).simulate(traj);
  std::vector<double> d;
  for (size_t i = 0; i < a.scans.size(); ++i)
    for (size_t k = 0; k < a.scans[i].size(); ++k)
      if (std::isfinite(a.scans[i][k]) && std::isfinite(b.scans[i][k])) d.push_back(b.scans[i][k] - a.scans[i][k]);
  ASSERT_GT(d.size(), 30000u);
  EXPECT_NEAR(std::accumulate(d.begin(), d.end(), 0.0) / d.size(), 0.0, 0.001);
  EXPECT_NEAR(stddev(d), 0.02, 0.001);
}

// The odometry's end-point error over 1000 seeds against the first-order prediction of the motion model
// applied to 0.22 m increments (1.1 m/s at 50 Hz: the 0.2 m threshold is crossed every 10 ticks). With 1000
// samples a standard deviation is estimated within about 2.2 % (1 sigma); the tolerance is 10 %. Noise
// applied per 50 Hz tick instead of per increment would be sqrt(10) times smaller and fail.
TEST(WheelOdometry, DriftOnAStraightLineMatchesTheMotionModel) {
  RunSimulatorConfig c;  // the defaults, without the rotation terms a straight line does not excite
  c.odometry.alpha1 = c.odometry.alpha4 = 0.0;
  const double L = 0.22;
  const int n = 50;  // 11 m
  const std::vector<Pose2D> motion = ticks(drive({-0.5, 0.0, 0.0}, 1.1, 0.0, 10.0));
  ASSERT_EQ(motion.size(), 501u);
  std::vector<double> along, lateral, heading;
  for (uint64_t seed = 1; seed <= 1000; ++seed) {
    c.odometry.seed = seed;
    const Pose2D o = simulateWheelOdometry(motion, c.odometry, c.noise_step_distance, c.noise_step_angle).back();
    along.push_back(o.x - 10.5);
    lateral.push_back(o.y);
    heading.push_back(o.yaw);
  }
  const double s_rot = std::sqrt(c.odometry.alpha2) * L;  // per rot1 / rot2 draw
  const double s_trans = std::sqrt(c.odometry.alpha3) * L;
  double lateral_var = 0.0;  // y = L * sum_k sin(heading before increment k + rot1_k), linearized
  for (int j = 1; j <= n; ++j) lateral_var += std::pow(n - j + 1, 2) + std::pow(n - j, 2);
  lateral_var *= L * L * s_rot * s_rot;
  EXPECT_NEAR(stddev(along), std::sqrt(n) * s_trans, 0.1 * std::sqrt(n) * s_trans);
  EXPECT_NEAR(stddev(heading), std::sqrt(2.0 * n) * s_rot, 0.1 * std::sqrt(2.0 * n) * s_rot);
  EXPECT_NEAR(stddev(lateral), std::sqrt(lateral_var), 0.1 * std::sqrt(lateral_var));
  // "A few % of the distance": the defaults' along-track spread over 11 m.
  EXPECT_GT(stddev(along) / 11.0, 0.01);
  EXPECT_LT(stddev(along) / 11.0, 0.05);
}

TEST(WheelOdometry, DriftOfATurnOnTheSpotMatchesTheMotionModel) {
  RunSimulatorConfig c;  // the defaults, without the translation terms a turn on the spot does not excite
  c.odometry.alpha2 = c.odometry.alpha3 = 0.0;
  const double r = 0.22;  // rad per increment (1.1 rad/s at 50 Hz)
  const int n = 57;       // 12.54 rad, two turns
  const std::vector<Pose2D> motion = ticks(drive({5.0, 2.0, 0.0}, 0.0, 1.1, n * r / 1.1));
  const Pose2D truth = motion.back();
  std::vector<double> heading;
  double sq_position = 0.0;
  for (uint64_t seed = 1; seed <= 1000; ++seed) {
    c.odometry.seed = seed;
    const Pose2D o = simulateWheelOdometry(motion, c.odometry, c.noise_step_distance, c.noise_step_angle).back();
    heading.push_back(std::remainder(o.yaw - truth.yaw, 2 * M_PI));
    sq_position += std::pow(o.x - 5.0, 2) + std::pow(o.y - 2.0, 2);
  }
  const double s_heading = std::sqrt(n * c.odometry.alpha1) * r;
  const double rms_position = std::sqrt(n * c.odometry.alpha4) * r;
  EXPECT_NEAR(stddev(heading), s_heading, 0.1 * s_heading);
  EXPECT_NEAR(std::sqrt(sq_position / 1000), rms_position, 0.1 * rms_position);
}

TEST(RunSimulator, OdometryIsContinuousBetweenIncrementsAndExactWithoutNoise) {
  const OccupancyMap m = hall();
  RunSimulatorConfig c;
  const TimedTrajectory traj = drive({4.0, 0.0, 0.5}, 1.0, 0.4, 8.0);
  const SimulatedRun run = RunSimulator(m, c).simulate(traj);
  for (size_t i = 1; i < run.odom.size(); ++i) {
    EXPECT_LT(std::hypot(run.odom[i].x - run.odom[i - 1].x, run.odom[i].y - run.odom[i - 1].y), 0.03);
    EXPECT_LT(std::abs(std::remainder(run.odom[i].yaw - run.odom[i - 1].yaw, 2 * M_PI)), 0.03);
  }
  c.noise_free = true;
  const SimulatedRun exact = RunSimulator(m, c).simulate(traj);
  // Exact odometry is the truth seen from the start pose (4, 0, 0.5): the odom frame starts there at zero.
  const double c0 = std::cos(0.5), s0 = std::sin(0.5);
  for (size_t i = 0; i < exact.odom.size(); ++i) {
    const Pose2D t = traj.at(exact.odom_times[i]);
    EXPECT_NEAR(exact.odom[i].x, c0 * (t.x - 4.0) + s0 * t.y, 1e-9);
    EXPECT_NEAR(exact.odom[i].y, -s0 * (t.x - 4.0) + c0 * t.y, 1e-9);
    EXPECT_NEAR(exact.odom[i].yaw, std::remainder(t.yaw - 0.5, 2 * M_PI), 1e-9);
  }
  EXPECT_EQ(exact.odom.front().x, 0.0);
  EXPECT_NEAR(exact.twist[10].v, 1.0, 1e-3);
  EXPECT_NEAR(exact.twist[10].w, 0.4, 1e-3);
}

TEST(RunSimulator, KidnappingMovesTheTruthButNotTheOdometry) {
  const OccupancyMap m = hall();
  RunSimulatorConfig c;
  c.noise_free = true;
  c.kidnap = {3.0, 4.0};
  const TimedTrajectory traj = drive({0.0, 0.0, 0.0}, 1.0, 0.0, 9.0);
  const SimulatedRun run = RunSimulator(m, c).simulate(traj);
  EXPECT_NEAR(run.odom_times.back(), 5.0, 1e-9);  // 9 s minus the 4 s jumped over
  for (size_t i = 0; i < run.truth_times.size(); ++i) {
    const double expected_x = run.truth_times[i] < 3.0 ? run.truth_times[i] : run.truth_times[i] + 4.0;
    EXPECT_NEAR(run.truth[i].x, expected_x, 1e-6) << "t=" << run.truth_times[i];
  }
  for (size_t i = 0; i < run.odom.size(); ++i) EXPECT_NEAR(run.odom[i].x, run.odom_times[i], 1e-6);
  EXPECT_NEAR(run.path_length, 5.0, 1e-6);
}

TEST(RunSimulator, TheSameSeedGivesTheSameRun) {
  const OccupancyMap m = hall();
  RunSimulatorConfig c;
  c.seed = 42;
  const TimedTrajectory traj = drive({1.0, 1.0, 0.0}, 1.0, 0.3, 5.0);
  const SimulatedRun a = RunSimulator(m, c).simulate(traj);
  c.threads = 2;
  const SimulatedRun b = RunSimulator(m, c).simulate(traj);
  c.seed = 43;
  const SimulatedRun d = RunSimulator(m, c).simulate(traj);
  EXPECT_EQ(a.scans, b.scans);
  EXPECT_EQ(a.odom.back().x, b.odom.back().x);
  EXPECT_NE(a.scans, d.scans);
  EXPECT_NE(a.odom.back().x, d.odom.back().x);
}

TEST(RunSimulator, RejectsATrajectoryThroughAWall) {
  const OccupancyMap m = hall();
  const TimedTrajectory traj = drive({7.0, 1.0, M_PI / 2}, 1.0, 0.0, 4.0);  // into the pillar at y = 3
  try {
    RunSimulator(m, RunSimulatorConfig{}).simulate(traj);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not drivable"), std::string::npos) << e.what();
  }
}
