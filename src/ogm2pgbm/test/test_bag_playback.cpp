// ogm2pgbm --bag: the bag plays with `rosbag play` and its scans are the ray casts from the ground truth.
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/ray_caster.h"

namespace {

std::mutex g_mutex;
std::map<double, sensor_msgs::LaserScan> g_scans;
std::map<double, geometry_msgs::PoseStamped> g_truth;

}  // namespace

TEST(BagPlayback, ScansMatchRayCastingFromTheGroundTruth) {
  const std::string map_yaml = std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  const std::string dir = "/tmp/ogm2pgbm_bag_test_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string bag = dir + "/run.bag";
  const std::string cmd = std::string(OGM2PGBM_EXE) + " " + map_yaml + " -o " + dir + "/m.pbstream --bag " + bag +
                          " --fov 270 --beams 1081 --range-max 10 --quiet --no-preview";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  ros::NodeHandle nh;
  ros::Subscriber s1 = nh.subscribe<sensor_msgs::LaserScan>(
      "/scan", 1000, boost::function<void(const sensor_msgs::LaserScan::ConstPtr&)>([](const sensor_msgs::LaserScan::ConstPtr& m) {
        std::lock_guard<std::mutex> l(g_mutex);
        g_scans[m->header.stamp.toSec()] = *m;
      }));
  ros::Subscriber s2 = nh.subscribe<geometry_msgs::PoseStamped>(
      "/ground_truth", 1000,
      boost::function<void(const geometry_msgs::PoseStamped::ConstPtr&)>([](const geometry_msgs::PoseStamped::ConstPtr& m) {
        std::lock_guard<std::mutex> l(g_mutex);
        g_truth[m->header.stamp.toSec()] = *m;
      }));
  ros::Duration(1.0).sleep();  // let the subscriptions connect before playing
  const std::string play = "rosbag play -q -r 20 " + bag;
  ASSERT_EQ(std::system(play.c_str()), 0) << play;
  ros::Duration(1.0).sleep();

  const bim_map_server::OccupancyMap map = bim_map_server::loadMap(map_yaml);
  const ogm2pgbm::RayCaster caster(map);
  std::lock_guard<std::mutex> l(g_mutex);
  ASSERT_GT(g_scans.size(), 200u);
  size_t compared = 0, beams = 0, mismatches = 0;
  for (const auto& [t, scan] : g_scans) {
    auto it = g_truth.find(t);
    if (it == g_truth.end()) continue;
    const auto& p = it->second.pose;
    const double yaw = 2.0 * std::atan2(p.orientation.z, p.orientation.w);
    ++compared;
    for (size_t i = 0; i < scan.ranges.size(); ++i) {
      const double a = yaw + scan.angle_min + i * scan.angle_increment;
      const ogm2pgbm::RayResult r = caster.cast(p.position.x, p.position.y, a, scan.range_max);
      const bool returned = r.hit() && r.range >= scan.range_min;
      ++beams;
      // The message's angles are float32: beam i's angle is off by up to about 1e-6 rad, which moves a return on
      // a wall met at a grazing angle by more than 0.1 mm. Tolerated: that slope times 1e-6 rad.
      double tolerance = 1e-4;
      if (returned) {
        const double da = 1e-6;
        const ogm2pgbm::RayResult lo = caster.cast(p.position.x, p.position.y, a - da, scan.range_max);
        const ogm2pgbm::RayResult hi = caster.cast(p.position.x, p.position.y, a + da, scan.range_max);
        if (lo.hit() && hi.hit()) tolerance += std::abs(hi.range - lo.range) / 2.0;
      }
      if (returned != std::isfinite(scan.ranges[i]) || (returned && std::abs(r.range - scan.ranges[i]) > tolerance))
        ++mismatches;
    }
  }
  EXPECT_EQ(compared, g_scans.size());  // every scan has its ground truth with the same stamp
  EXPECT_EQ(mismatches, 0u) << "of " << beams << " beams";
  EXPECT_EQ(g_scans.begin()->second.ranges.size(), 1081u);
  EXPECT_NEAR(g_scans.begin()->second.angle_min, -135.0 * M_PI / 180.0, 1e-6);
  std::filesystem::remove_all(dir);
}

// /tf_static is recorded latched (as `rosbag record` records robot_state_publisher's), so `rosbag play` latches
// it: a node subscribing in the middle of the playback (a restarted nodelet) still gets the laser's mounting.
TEST(BagPlayback, StaticTransformsAreLatched) {
  const std::string map_yaml = std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  const std::string dir = "/tmp/ogm2pgbm_bag_latch_test_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string bag_path = dir + "/run.bag";
  const std::string cmd = std::string(OGM2PGBM_EXE) + " " + map_yaml + " -o " + dir + "/m.pbstream --bag " + bag_path +
                          " --quiet --no-preview";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  {
    rosbag::Bag bag(bag_path);
    rosbag::View view(bag, rosbag::TopicQuery("/tf_static"));
    ASSERT_EQ(view.getConnections().size(), 1u);
    const auto& header = view.getConnections()[0]->header;
    ASSERT_TRUE(header);
    EXPECT_EQ(header->count("latching") ? header->at("latching") : "(none)", "1");
  }

  // Subscribed only after the bag started playing (and its one /tf_static message went out).
  const std::string play = "rosbag play -q " + bag_path + " & echo $! > " + dir + "/play.pid";
  ASSERT_EQ(std::system(play.c_str()), 0) << play;
  ros::Duration(2.5).sleep();
  ros::NodeHandle nh;
  std::mutex m;
  size_t received = 0;
  ros::Subscriber s = nh.subscribe<tf2_msgs::TFMessage>(
      "/tf_static", 10, boost::function<void(const tf2_msgs::TFMessage::ConstPtr&)>([&](const tf2_msgs::TFMessage::ConstPtr& msg) {
        std::lock_guard<std::mutex> l(m);
        received += msg->transforms.size();
      }));
  for (int i = 0; i < 50; ++i) {
    {
      std::lock_guard<std::mutex> l(m);
      if (received > 0) break;
    }
    ros::Duration(0.1).sleep();
  }
  s.shutdown();
  EXPECT_EQ(std::system(("kill $(cat " + dir + "/play.pid) 2>/dev/null; wait").c_str()), 0);
  std::lock_guard<std::mutex> l(m);
  EXPECT_EQ(received, 1u) << "a late subscriber did not get the latched /tf_static";
  std::filesystem::remove_all(dir);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_bag_playback");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
