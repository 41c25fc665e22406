// readRecordedRun: a bag written by SimulatedBagWriter reads back with its scans, trajectories and mounts; bags
// that cannot be replayed are rejected naming the bag and what is missing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include "ogm2pgbm/bag_reader.h"
#include "ogm2pgbm/bag_writer.h"

namespace {

std::string tempPath(const std::string& name) {
  return "/tmp/ogm2pgbm_test_bag_reader_" + std::to_string(::getpid()) + "_" + name;
}

// 1 s of a robot turning on the spot at 0.5 rad/s; scans at 10 Hz, odometry and truth at 50 Hz.
void writeRun(const std::string& path, bool with_truth) {
  ogm2pgbm::BagFrames frames;
  frames.laser_x = 0.2;
  frames.laser_yaw = 0.1;
  ogm2pgbm::SimulatedBagWriter w(path, frames);
  w.writeStaticTransforms(ros::Time(100.0));
  const ogm2pgbm::LaserSpec spec = ogm2pgbm::LaserSpec::fromFieldOfView(11, M_PI, 0.1, 10.0);
  for (int i = 0; i <= 50; ++i) {
    const double t = 100.0 + 0.02 * i;
    w.writeOdometry(ros::Time(t), {1.0, 0.0, 0.5 * 0.02 * i}, 0.0, 0.5);
    if (with_truth) w.writeGroundTruth(ros::Time(t), {3.0, 2.0, 1.0 + 0.5 * 0.02 * i});
    if (i % 5 == 0) w.writeScan(ros::Time(t), spec, std::vector<float>(11, 2.0f), 0.1, 0.0);
  }
  w.close();
}

}  // namespace

TEST(BagReader, ReadsBackASimulatedRun) {
  const std::string path = tempPath("run.bag");
  writeRun(path, true);
  const ogm2pgbm::RecordedRun run = ogm2pgbm::readRecordedRun(path);
  EXPECT_EQ(run.scans.size(), 11u);
  EXPECT_EQ(run.scans.front().ranges.size(), 11u);
  EXPECT_EQ(run.base_frame, "base_link");
  ASSERT_EQ(run.mounts.count("laser"), 1u);
  EXPECT_NEAR(run.mounts.at("laser").x, 0.2, 1e-9);
  EXPECT_NEAR(run.mounts.at("laser").yaw, 0.1, 1e-6);
  ogm2pgbm::Pose2D p;
  ASSERT_TRUE(ogm2pgbm::RecordedRun::at(run.truth, 100.51, &p));  // between two samples
  EXPECT_NEAR(p.x, 3.0, 1e-9);
  EXPECT_NEAR(p.yaw, 1.0 + 0.5 * 0.51, 1e-6);
  ASSERT_TRUE(ogm2pgbm::RecordedRun::at(run.odom, 100.5, &p));
  EXPECT_NEAR(p.yaw, 0.25, 1e-6);
  EXPECT_FALSE(ogm2pgbm::RecordedRun::at(run.odom, 101.5, &p)) << "extrapolated past the recording";
  EXPECT_FALSE(ogm2pgbm::RecordedRun::at(run.truth, 99.0, &p)) << "extrapolated before the recording";
  std::remove(path.c_str());
}

TEST(BagReader, RejectsBagsThatCannotBeReplayedNamingThem) {
  auto message = [](const std::string& path, const ogm2pgbm::RecordedRunTopics& topics = {}) -> std::string {
    try {
      ogm2pgbm::readRecordedRun(path, topics);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  const std::string missing = tempPath("missing.bag");
  EXPECT_NE(message(missing).find(missing), std::string::npos) << message(missing);

  const std::string garbage = tempPath("garbage.bag");
  std::ofstream(garbage) << "not a bag";
  EXPECT_NE(message(garbage).find(garbage), std::string::npos) << message(garbage);

  const std::string no_truth = tempPath("no_truth.bag");
  writeRun(no_truth, false);
  EXPECT_NE(message(no_truth).find("/ground_truth"), std::string::npos) << message(no_truth);
  ogm2pgbm::RecordedRunTopics other;
  other.scan = "/front_scan";
  EXPECT_NE(message(no_truth, other).find("no sensor_msgs/LaserScan on /front_scan"), std::string::npos)
      << message(no_truth, other);
  for (const auto& p : {garbage, no_truth}) std::remove(p.c_str());
}
