// The graph localizer nodelet on simulated bags played with `rosbag play --clock`: accuracy from a known start,
// determinism, /initialpose, a looping bag, a map written by real Cartographer, bad inputs.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <gtest/gtest.h>
#include <nodelet/NodeletList.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <ros/ros.h>
#include <ros/topic.h>
#include <rosgraph_msgs/Clock.h>
#include <rosgraph_msgs/Log.h>
#include <tf2_ros/transform_broadcaster.h>
#include <sensor_msgs/LaserScan.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "ogm2pgbm/ray_caster.h"

#include "bim_map_server/map_io.h"
#include "graph_localizer/LocalizationStatus.h"
#include "ogm2pgbm/pbstream_writer.h"
#include "ogm2pgbm/pipeline.h"
#include "test_world.h"

namespace fs = std::filesystem;
using graph_localizer::LocalizationStatus;

namespace {

std::string g_dir;

struct Recorder {
  std::mutex mutex;
  std::map<double, geometry_msgs::Pose> truth, estimate;
  std::vector<std::pair<double, geometry_msgs::Pose>> estimates_in_order;
  std::vector<uint8_t> states;
  std::vector<std::string> warnings;  // /rosout at WARN and above
  void clear() {
    std::lock_guard<std::mutex> l(mutex);
    truth.clear();
    estimate.clear();
    estimates_in_order.clear();
    states.clear();
  }
} g_rec;

double yawOf(const geometry_msgs::Pose& p) { return 2.0 * std::atan2(p.orientation.z, p.orientation.w); }

// Route: the map builder's coverage path of `map`, timed at 0.8 m/s, as simulate_run's trajectory CSV.
void writeTrajectory(const bim_map_server::OccupancyMap& map, const std::string& csv, double max_duration) {
  ogm2pgbm::Ogm2PgbmOptions o;
  o.speed = 0.8;
  o.angular_speed = 1.0;
  o.start_time = 0.0;
  o.waypoints.max_yaw_step = 0.2;
  const ogm2pgbm::Ogm2PgbmResult r = ogm2pgbm::Ogm2PgbmPipeline(o).run(map);
  std::ofstream out(csv);
  out << "t,x,y,yaw\n";
  for (size_t i = 0; i < r.poses.size() && r.times[i] <= max_duration; ++i)
    out << r.times[i] << "," << r.poses[i].x << "," << r.poses[i].y << "," << r.poses[i].yaw << "\n";
}

// The first pose of a trajectory CSV written by writeTrajectory (t,x,y,yaw).
bool firstRoutePose(const std::string& csv, double* x, double* y, double* yaw) {
  std::ifstream in(csv);
  std::string header, first;
  double t;
  return std::getline(in, header) && std::getline(in, first) &&
         std::sscanf(first.c_str(), "%lf,%lf,%lf,%lf", &t, x, y, yaw) == 4;
}

void run(const std::string& cmd) { ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd; }

bool loadLocalizer(const std::string& name, const std::map<std::string, std::string>& params,
                   const std::map<std::string, double>& numbers = {}, bool own_status_topic = false,
                   const std::map<std::string, std::string>& remaps = {}) {
  ros::NodeHandle nh;
  for (const auto& kv : params) nh.setParam("/" + name + "/" + kv.first, kv.second);
  for (const auto& kv : numbers) nh.setParam("/" + name + "/" + kv.first, kv.second);
  ros::ServiceClient client = nh.serviceClient<nodelet::NodeletLoad>("/manager/load_nodelet");
  if (!client.waitForExistence(ros::Duration(20.0))) return false;
  nodelet::NodeletLoad srv;
  srv.request.name = "/" + name;
  srv.request.type = "graph_localizer/GraphLocalizerNodelet";
  if (own_status_topic) {
    srv.request.remap_source_args = {"graph_localizer/status"};
    srv.request.remap_target_args = {"/" + name + "/status"};
  }
  for (const auto& [from, to] : remaps) {
    srv.request.remap_source_args.push_back(from);
    srv.request.remap_target_args.push_back(to);
  }
  return client.call(srv) && srv.response.success;
}

void unloadLocalizer(const std::string& name) {
  ros::NodeHandle nh;
  ros::ServiceClient client = nh.serviceClient<nodelet::NodeletUnload>("/manager/unload_nodelet");
  nodelet::NodeletUnload srv;
  srv.request.name = "/" + name;
  client.call(srv);
  ros::NodeHandle(std::string("/") + name).deleteParam("");
}

// Sets sim time to just before a bag's start, so that a localizer loaded now sees no jump back when the
// bag starts (tf2's listener clears its buffer on a jump back, racing with the bag's first transforms).
void rewindClock(double t) {
  static ros::Publisher clock = ros::NodeHandle().advertise<rosgraph_msgs::Clock>("/clock", 10);
  rosgraph_msgs::Clock c;
  c.clock = ros::Time(t);
  for (int i = 0; i < 10; ++i) {
    clock.publish(c);
    ros::WallDuration(0.05).sleep();
  }
}

void play(const std::string& bag, double rate = 2.0, double seconds = 0.0) {
  ros::WallDuration(1.0).sleep();
  // -d 2: subscribers connect before the first message, so every run sees every scan. -u: only the first seconds.
  run("rosbag play -q --clock -d 2 -r " + std::to_string(rate) + (seconds > 0.0 ? " -u " + std::to_string(seconds) : "") +
      " " + bag);
  ros::WallDuration(1.5).sleep();
}

struct Errors {
  double rmse = 0.0, rot_rmse_deg = 0.0, max = 0.0;
  size_t n = 0;
};

// Estimate vs ground truth at equal stamps, after `skip` s of each estimate stream.
Errors errors(double from_time = -1.0, const graph_localizer::Pose2& frame = graph_localizer::Pose2()) {
  std::lock_guard<std::mutex> l(g_rec.mutex);
  Errors e;
  double se = 0.0, sr = 0.0;
  for (const auto& [t, est] : g_rec.estimate) {
    if (t < from_time) continue;
    auto it = g_rec.truth.find(t);
    if (it == g_rec.truth.end()) continue;
    const graph_localizer::Pose2 gt = frame * graph_localizer::Pose2(it->second.position.x, it->second.position.y, yawOf(it->second));
    const double d = std::hypot(est.position.x - gt.x, est.position.y - gt.y);
    const double r = graph_localizer::normalizeAngle(yawOf(est) - gt.yaw);
    se += d * d;
    sr += r * r;
    e.max = std::max(e.max, d);
    ++e.n;
  }
  if (e.n) {
    e.rmse = std::sqrt(se / e.n);
    e.rot_rmse_deg = std::sqrt(sr / e.n) * 180.0 / M_PI;
  }
  std::printf("  %zu poses: RMSE %.2f cm, max %.2f cm, rotation RMSE %.3f deg\n", e.n, 100 * e.rmse, 100 * e.max, e.rot_rmse_deg);
  return e;
}

class Fixture {
 public:
  Fixture() {
    char tmpl[] = "/tmp/graph_localizer_node_test_XXXXXX";
    g_dir = mkdtemp(tmpl);
    const bim_map_server::OccupancyMap map = graph_localizer::test::building();
    bim_map_server::saveMap(map, g_dir + "/building");
    const ogm2pgbm::Ogm2PgbmResult r = ogm2pgbm::Ogm2PgbmPipeline(ogm2pgbm::Ogm2PgbmOptions{}).run(map);
    ogm2pgbm::writePbstream(r.map, g_dir + "/building.pbstream");
    writeTrajectory(map, g_dir + "/route.csv", 40.0);
    run(std::string(SIMULATE_RUN) + " --world " + g_dir + "/building.yaml --trajectory " + g_dir +
        "/route.csv --out " + g_dir + "/run.bag --seed 3 --quiet > /dev/null");
  }
};

}  // namespace

TEST(GraphLocalizerNode, TracksABagFromAKnownStartWithinThreeCentimetres) {
  static Fixture fixture;
  g_rec.clear();
  double x0, y0, a0;
  ASSERT_TRUE(firstRoutePose(g_dir + "/route.csv", &x0, &y0, &a0));
  auto loadAtStart = [&] {
    return loadLocalizer("gl", {{"pbstream", g_dir + "/building.pbstream"}},
                         {{"initial_pose_x", x0}, {"initial_pose_y", y0}, {"initial_pose_a", a0}});
  };
  ASSERT_TRUE(loadAtStart());
  play(g_dir + "/run.bag");
  const Errors e = errors();
  EXPECT_GT(e.n, 500u);
  EXPECT_LT(e.rmse, 0.03);
  EXPECT_LT(e.rot_rmse_deg, 0.3);
  {
    std::lock_guard<std::mutex> l(g_rec.mutex);
    ASSERT_FALSE(g_rec.states.empty());
    EXPECT_EQ(g_rec.states.back(), LocalizationStatus::TRACKING);
  }

  // Determinism: the same bag again (after a fresh load) gives the same poses. Both at real time, so that on
  // a loaded machine no scan is dropped for lack of time (a dropped scan is a different input).
  unloadLocalizer("gl");
  g_rec.clear();
  rewindClock(1700000000.0 - 1.0);
  ASSERT_TRUE(loadAtStart());
  play(g_dir + "/run.bag", 1.0, 20.0);  // the first half of the bag: corners, a doorway, the motion filter
  const auto first_run = g_rec.estimates_in_order;
  unloadLocalizer("gl");
  g_rec.clear();
  rewindClock(1700000000.0 - 1.0);
  ASSERT_TRUE(loadAtStart());
  play(g_dir + "/run.bag", 1.0, 20.0);
  const auto second_run = g_rec.estimates_in_order;
  // The last scans of the bag may or may not find odometry after them before playback ends; every other scan is
  // processed in both runs and must give the same pose: the pipeline is deterministic (no random sampling,
  // single-threaded solvers), but two runs in one process can still differ in the last bit of a double
  // (about 1e-15 m), so "the same" is to a nanometre.
  std::map<double, geometry_msgs::Pose> a(first_run.begin(), first_run.end()), b(second_run.begin(), second_run.end());
  // One estimate per scan: two instances publishing at once would show up as repeated stamps.
  EXPECT_EQ(a.size(), first_run.size());
  EXPECT_EQ(b.size(), second_run.size());
  size_t common = 0, differing = 0;
  double first_t = -1.0, max_diff = 0.0;
  for (const auto& [t, p] : a) {
    auto it = b.find(t);
    if (it == b.end()) continue;
    ++common;
    const bool d = std::abs(p.position.x - it->second.position.x) > 1e-9 ||
                   std::abs(p.position.y - it->second.position.y) > 1e-9 ||
                   std::abs(p.orientation.z - it->second.orientation.z) > 1e-9;
    differing += d;
    if (d && first_t < 0.0) first_t = t - a.begin()->first;
    max_diff = std::max(max_diff, std::hypot(p.position.x - it->second.position.x, p.position.y - it->second.position.y));
  }
  for (const auto& [t, p] : a)
    if (!b.count(t)) std::printf("  only in run 1: t=%.3f\n", t - a.begin()->first);
  for (const auto& [t, p] : b)
    if (!a.count(t)) std::printf("  only in run 2: t=%.3f\n", t - a.begin()->first);
  std::printf("  determinism: %zu common poses, %zu differ (first at %.3f s, max %.3g m)\n", common, differing, first_t, max_diff);
  EXPECT_GE(common + 5, std::max(a.size(), b.size()));
  EXPECT_EQ(differing, 0u) << "of " << common;

  // A looping bag: time jumps back; the localizer resets to its initial pose and tracks again.
  g_rec.clear();
  play(g_dir + "/run.bag");
  const Errors again = errors();
  EXPECT_GT(again.n, 500u);
  EXPECT_LT(again.rmse, 0.03);
  unloadLocalizer("gl");
}

TEST(GraphLocalizerNode, InitialPoseRelocatesIt) {
  static Fixture fixture;
  g_rec.clear();
  // Started 1.5 m and 40 degrees off, outside its local search window: it does not find the robot there...
  double x0, y0, a0;
  ASSERT_TRUE(firstRoutePose(g_dir + "/route.csv", &x0, &y0, &a0));
  ASSERT_TRUE(loadLocalizer("gl2", {{"pbstream", g_dir + "/building.pbstream"}},
                            {{"initial_pose_x", x0 + 1.5}, {"initial_pose_y", y0}, {"initial_pose_a", a0 + 0.7}}));
  ros::NodeHandle nh;
  ros::Publisher initial = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("/initialpose", 1, true);
  // ... until rviz's "2D Pose Estimate" puts it near the truth 5 s into the run (0.3 m off).
  std::thread publisher([&] {
    ros::Time start = ros::Time(0);
    while (ros::ok()) {
      {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        if (!g_rec.truth.empty()) {
          if (start.isZero()) start = ros::Time(g_rec.truth.begin()->first);
          const auto& last = *g_rec.truth.rbegin();
          if (last.first - start.toSec() > 5.0) {
            geometry_msgs::PoseWithCovarianceStamped p;
            p.header.frame_id = "map";
            p.header.stamp = ros::Time(last.first);
            p.pose.pose = last.second;
            p.pose.pose.position.x += 0.3;
            initial.publish(p);
            return;
          }
        }
      }
      ros::WallDuration(0.05).sleep();
    }
  });
  play(g_dir + "/run.bag");
  publisher.join();
  double start;
  {
    std::lock_guard<std::mutex> l(g_rec.mutex);
    ASSERT_FALSE(g_rec.truth.empty());
    start = g_rec.truth.begin()->first;
  }
  const Errors after = errors(start + 10.0);
  EXPECT_GT(after.n, 300u);
  EXPECT_LT(after.rmse, 0.05);
  unloadLocalizer("gl2");
}

// The offline replay tool (the README's accuracy and timing figures) runs the same core on the same bag: it
// tracks within the nodelet's bound, and names a bag it cannot read.
TEST(GraphLocalizerNode, ReplayToolTracksTheBagAndNamesBadInput) {
  static Fixture fixture;
  auto capture = [](const std::string& cmd, int* code) {
    std::string out;
    FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
    char buf[512];
    while (p && std::fgets(buf, sizeof buf, p)) out += buf;
    *code = p ? ::pclose(p) : -1;
    return out;
  };
  int code = 0;
  const std::string out = capture(std::string(GRAPH_LOCALIZER_REPLAY) + " --bag " + g_dir + "/run.bag --pbstream " +
                                      g_dir + "/building.pbstream",
                                  &code);
  ASSERT_EQ(code, 0) << out;
  const size_t at = out.find("RMSE ");
  ASSERT_NE(at, std::string::npos) << out;
  const double rmse_cm = std::atof(out.c_str() + at + 5);
  EXPECT_GT(rmse_cm, 0.0) << out;
  EXPECT_LT(rmse_cm, 3.0) << out;
  EXPECT_NE(out.find(" 0 lost episode(s)"), std::string::npos) << out;
  EXPECT_NE(out.find("processing time per scan: median"), std::string::npos) << out;

  const std::string missing = g_dir + "/no_such.bag";
  const std::string bad = capture(std::string(GRAPH_LOCALIZER_REPLAY) + " --bag " + missing + " --pbstream " + g_dir +
                                      "/building.pbstream",
                                  &code);
  EXPECT_NE(code, 0);
  EXPECT_NE(bad.find(missing), std::string::npos) << bad;
  const std::string typo = capture(std::string(GRAPH_LOCALIZER_REPLAY) + " --bag " + g_dir + "/run.bag --pbstream " +
                                       g_dir + "/building.pbstream --set window_sise=10",
                                   &code);
  EXPECT_NE(code, 0);
  EXPECT_NE(typo.find("window_sise: no such graph_localizer parameter"), std::string::npos) << typo;
  // A hand-off as GMCL would send it: one outside the building is never taken (its whole scan would lie behind
  // walls), so the run never tracks; a malformed one is named.
  const std::string outside = capture(std::string(GRAPH_LOCALIZER_REPLAY) + " --bag " + g_dir + "/run.bag --pbstream " +
                                          g_dir + "/building.pbstream --handoff 0,-50,-50,0",
                                      &code);
  EXPECT_NE(code, 0);
  EXPECT_NE(outside.find("never tracking"), std::string::npos) << outside;
  const std::string malformed = capture(std::string(GRAPH_LOCALIZER_REPLAY) + " --bag " + g_dir + "/run.bag --pbstream " +
                                            g_dir + "/building.pbstream --handoff 1,2,3",
                                        &code);
  EXPECT_NE(code, 0);
  EXPECT_NE(malformed.find("--handoff 1,2,3: expected T,X,Y,YAW"), std::string::npos) << malformed;
}

TEST(GraphLocalizerNode, TracksOnAMapWrittenByRealCartographer) {
  // The original project's building: the real Cartographer pbstream is the map, OGM_empty the world.
  const std::string ogm = std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  const std::string dir = g_dir.empty() ? "/tmp" : g_dir;
  const bim_map_server::OccupancyMap world = bim_map_server::loadMap(ogm);
  writeTrajectory(world, dir + "/office_route.csv", 35.0);
  run(std::string(SIMULATE_RUN) + " --world " + ogm + " --trajectory " + dir + "/office_route.csv --out " + dir +
      "/office.bag --seed 5 --quiet > /dev/null");
  double x0, y0, a0;
  ASSERT_TRUE(firstRoutePose(dir + "/office_route.csv", &x0, &y0, &a0));
  g_rec.clear();
  ASSERT_TRUE(loadLocalizer("gl3", {{"pbstream", std::string(SHARED_DATA_DIR) + "/pbstream/ogm2pgbm_empty_office.pbstream"}},
                            {{"initial_pose_x", x0}, {"initial_pose_y", y0}, {"initial_pose_a", a0}}));
  play(dir + "/office.bag");
  // The ground truth is in the BIM's frame; Cartographer's SLAM map of the building carries its drift (its lower
  // rooms sit up to 0.3 m off the BIM, the rest within 0.1 m), and a localizer on that map can only be as
  // right as the map: tracking must hold, within the map's own error. This route runs through the lower rooms,
  // so a localizer that follows the map faithfully is up to ~0.3 m off the BIM's truth there.
  const Errors e = errors();
  EXPECT_GT(e.n, 400u);
  EXPECT_LT(e.rmse, 0.3);
  EXPECT_LT(e.max, 0.45);
  std::lock_guard<std::mutex> l(g_rec.mutex);
  ASSERT_FALSE(g_rec.states.empty());
  size_t tracking = 0;
  for (uint8_t s : g_rec.states) {
    EXPECT_NE(s, LocalizationStatus::LOST);
    tracking += s == LocalizationStatus::TRACKING;
  }
  EXPECT_GT(tracking, g_rec.states.size() / 2);
  unloadLocalizer("gl3");
}

// A localizer (re)started in a running system says so on its latched status at once, before any scan: GMCL,
// dormant while the previous one tracked, wakes on it even when the new one cannot use the scans yet.
TEST(GraphLocalizerNode, PublishesItsStatusBeforeTheFirstScan) {
  ASSERT_TRUE(loadLocalizer("started", {{"pbstream", std::string(SHARED_DATA_DIR) + "/pbstream/ogm2pgbm_empty_office.pbstream"}},
                            {}, true));
  auto status = ros::topic::waitForMessage<LocalizationStatus>("/started/status", ros::Duration(10.0));
  ASSERT_TRUE(status) << "no status without scans";
  EXPECT_NE(status->state, LocalizationStatus::TRACKING);
  EXPECT_FALSE(status->publishing_tf);
  EXPECT_EQ(status->message.rfind("started", 0), 0u) << status->message;
  unloadLocalizer("started");
}

TEST(GraphLocalizerNode, BadMapsLeaveTheManagerAlive) {
  const std::string dir = g_dir.empty() ? "/tmp" : g_dir;
  std::ofstream(dir + "/garbage.pbstream") << "this is not a pbstream";
  ASSERT_TRUE(loadLocalizer("bad1", {{"pbstream", dir + "/garbage.pbstream"}}, {}, true));
  ASSERT_TRUE(loadLocalizer("bad2", {{"pbstream", dir + "/missing.pbstream"}}, {}, true));
  ros::NodeHandle nh;
  for (const char* topic : {"/bad1/status", "/bad2/status"}) {
    auto status = ros::topic::waitForMessage<LocalizationStatus>(topic, ros::Duration(5.0));
    ASSERT_TRUE(status) << topic;
    EXPECT_EQ(status->state, LocalizationStatus::IDLE);
    EXPECT_NE(status->message.find("pbstream"), std::string::npos) << status->message;
  }
  ros::ServiceClient list = nh.serviceClient<nodelet::NodeletList>("/manager/list");
  nodelet::NodeletList l;
  ASSERT_TRUE(list.call(l));
  EXPECT_GE(l.response.nodelets.size(), 2u);
  unloadLocalizer("bad1");
  unloadLocalizer("bad2");
}

// Bad scans and missing tf on a live nodelet: NaN / inf / empty scans and scans whose frame has no transform are
// skipped with a warning naming them; the nodelet then localizes from the first good scan.
TEST(GraphLocalizerNode, BadScansAndMissingTfAreSkippedWithAWarning) {
  const bim_map_server::OccupancyMap map = graph_localizer::test::building();
  const std::string dir = g_dir.empty() ? "/tmp" : g_dir;
  if (g_dir.empty()) {
    bim_map_server::saveMap(map, dir + "/building_bad");
    ogm2pgbm::writePbstream(ogm2pgbm::Ogm2PgbmPipeline(ogm2pgbm::Ogm2PgbmOptions{}).run(map).map, dir + "/building.pbstream");
  }
  const graph_localizer::Pose2 robot(4.0, 3.0, 0.3);
  ros::NodeHandle nh;
  ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  ros::Publisher scans = nh.advertise<sensor_msgs::LaserScan>("/bad3/scan", 100);
  tf2_ros::TransformBroadcaster tf;
  std::mutex m;
  std::vector<geometry_msgs::PoseWithCovarianceStamped> poses;
  std::vector<uint8_t> states;
  ros::Subscriber pose_sub = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>(
      "/bad3/graph_pose", 100, boost::function<void(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr&)>(
                                   [&](const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& p) {
                                     std::lock_guard<std::mutex> l(m);
                                     poses.push_back(*p);
                                   }));
  ros::Subscriber status_sub = nh.subscribe<LocalizationStatus>(
      "/bad3/status", 100, boost::function<void(const LocalizationStatus::ConstPtr&)>([&](const LocalizationStatus::ConstPtr& s) {
        std::lock_guard<std::mutex> l(m);
        states.push_back(s->state);
      }));
  {
    std::lock_guard<std::mutex> l(g_rec.mutex);
    g_rec.warnings.clear();
  }
  // A fresh clock far after the bags (a jump forward), before the nodelet exists.
  double t = 1800000000.0;
  rewindClock(t - 1.0);
  ASSERT_TRUE(loadLocalizer("bad3", {{"pbstream", dir + "/building.pbstream"}},
                            {{"initial_pose_x", robot.x}, {"initial_pose_y", robot.y}, {"initial_pose_a", robot.yaw}}, true,
                            {{"scan", "/bad3/scan"}, {"graph_pose", "/bad3/graph_pose"}}));
  ros::WallDuration(1.0).sleep();

  const ogm2pgbm::RayCaster caster(map);
  const ogm2pgbm::LaserSpec spec = ogm2pgbm::LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
  const auto rays = caster.scan(robot.x, robot.y, robot.yaw, spec, {});
  sensor_msgs::LaserScan good;
  good.header.frame_id = "base_link";
  good.angle_min = spec.angle_min;
  good.angle_increment = spec.angle_increment;
  good.angle_max = spec.angle_min + spec.angle_increment * (spec.num_beams - 1);
  good.range_min = spec.range_min;
  good.range_max = spec.range_max;
  for (const auto& r : rays) good.ranges.push_back(r.hit() ? static_cast<float>(r.range) : std::numeric_limits<float>::infinity());

  // One step: clock, odom -> base_link at the robot (odom = map), then the scan.
  auto step = [&](sensor_msgs::LaserScan scan) {
    t += 0.025;
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t);
    clock.publish(c);
    geometry_msgs::TransformStamped odom;
    odom.header.stamp = ros::Time(t);
    odom.header.frame_id = "odom";
    odom.child_frame_id = "base_link";
    odom.transform.translation.x = robot.x;
    odom.transform.translation.y = robot.y;
    odom.transform.rotation.z = std::sin(robot.yaw / 2);
    odom.transform.rotation.w = std::cos(robot.yaw / 2);
    tf.sendTransform(odom);
    odom.header.stamp = ros::Time(t + 0.0125);
    tf.sendTransform(odom);
    scan.header.stamp = ros::Time(t);
    scans.publish(scan);
    ros::WallDuration(0.02).sleep();
  };
  auto warned = [&](const std::string& what) {
    for (int i = 0; i < 100; ++i) {
      {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        for (const auto& w : g_rec.warnings)
          if (w.find(what) != std::string::npos) return true;
      }
      ros::WallDuration(0.05).sleep();
    }
    return false;
  };
  auto tracking = [&] {
    std::lock_guard<std::mutex> l(m);
    return std::count(states.begin(), states.end(), LocalizationStatus::TRACKING) > 0 || !poses.empty();
  };

  sensor_msgs::LaserScan nan = good, inf = good, empty = good, nowhere = good;
  std::fill(nan.ranges.begin(), nan.ranges.end(), std::numeric_limits<float>::quiet_NaN());
  std::fill(inf.ranges.begin(), inf.ranges.end(), std::numeric_limits<float>::infinity());
  empty.ranges.clear();
  nowhere.header.frame_id = "laser_without_tf";
  for (int i = 0; i < 10; ++i) step(nan);
  EXPECT_TRUE(warned("has no valid return"));
  for (int i = 0; i < 10; ++i) step(inf);
  for (int i = 0; i < 10; ++i) step(empty);
  for (int i = 0; i < 40; ++i) step(nowhere);
  EXPECT_TRUE(warned("laser_without_tf"));
  EXPECT_FALSE(tracking()) << "localized from scans it should have skipped";

  for (int i = 0; i < 40; ++i) step(good);
  ros::WallDuration(1.0).sleep();
  {
    std::lock_guard<std::mutex> l(m);
    ASSERT_FALSE(poses.empty()) << "no graph_pose after good scans";
    const auto& p = poses.back().pose.pose.position;
    EXPECT_LT(std::hypot(p.x - robot.x, p.y - robot.y), 0.05);
    ASSERT_FALSE(states.empty());
    EXPECT_EQ(states.back(), LocalizationStatus::TRACKING);
  }
  unloadLocalizer("bad3");
}

// A robot standing still in the test building, driven step by step on a fresh sim clock: each step publishes
// the clock, odom -> base_link and one scan to its own localizer instance `name` (loaded by start()).
class StandingRobot {
 public:
  StandingRobot(const std::string& name, const graph_localizer::Pose2& robot, double clock_start)
      : name_(name), robot_(robot), t_(clock_start), map_(graph_localizer::test::building()), caster_(map_) {
    ros::NodeHandle nh;
    clock_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    scans_ = nh.advertise<sensor_msgs::LaserScan>("/" + name + "/scan", 100);
    pose_sub_ = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>(
        "/" + name + "/graph_pose", 100,
        boost::function<void(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr&)>(
            [this](const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& p) {
              std::lock_guard<std::mutex> l(mutex_);
              poses_.push_back(*p);
            }));
    status_sub_ = nh.subscribe<LocalizationStatus>(
        "/" + name + "/status", 100, boost::function<void(const LocalizationStatus::ConstPtr&)>([this](const LocalizationStatus::ConstPtr& m) {
          std::lock_guard<std::mutex> l(mutex_);
          states_.push_back(m->state);
        }));
    const ogm2pgbm::LaserSpec spec = ogm2pgbm::LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
    good_.header.frame_id = "base_link";
    good_.angle_min = spec.angle_min;
    good_.angle_increment = spec.angle_increment;
    good_.angle_max = spec.angle_min + spec.angle_increment * (spec.num_beams - 1);
    good_.range_min = spec.range_min;
    good_.range_max = spec.range_max;
    for (const auto& r : caster_.scan(robot.x, robot.y, robot.yaw, spec, {}))
      good_.ranges.push_back(r.hit() ? static_cast<float>(r.range) : std::numeric_limits<float>::infinity());
  }
  ~StandingRobot() { unloadLocalizer(name_); }

  bool start(const std::string& pbstream) {
    {
      std::lock_guard<std::mutex> l(g_rec.mutex);
      g_rec.warnings.clear();
    }
    rewindClock(t_ - 1.0);  // a jump forward from the earlier tests, before the nodelet exists
    const bool ok = loadLocalizer(name_, {{"pbstream", pbstream}},
                                  {{"initial_pose_x", robot_.x}, {"initial_pose_y", robot_.y}, {"initial_pose_a", robot_.yaw}},
                                  true, {{"scan", "/" + name_ + "/scan"}, {"graph_pose", "/" + name_ + "/graph_pose"}});
    ros::WallDuration(1.0).sleep();
    return ok;
  }

  const sensor_msgs::LaserScan& good() const { return good_; }

  // One step: odom -> base_link is `odom_offset` * (the robot in the map), then the scan.
  void step(sensor_msgs::LaserScan scan) {
    t_ += 0.025;
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t_);
    clock_.publish(c);
    const graph_localizer::Pose2 odom_pose = odom_offset * robot_;
    geometry_msgs::TransformStamped odom;
    odom.header.stamp = ros::Time(t_);
    odom.header.frame_id = "odom";
    odom.child_frame_id = "base_link";
    odom.transform.translation.x = odom_pose.x;
    odom.transform.translation.y = odom_pose.y;
    odom.transform.rotation.z = std::sin(odom_pose.yaw / 2);
    odom.transform.rotation.w = std::cos(odom_pose.yaw / 2);
    tf_.sendTransform(odom);
    odom.header.stamp = ros::Time(t_ + 0.0125);
    tf_.sendTransform(odom);
    scan.header.stamp = ros::Time(t_);
    scans_.publish(scan);
    ros::WallDuration(0.02).sleep();
  }
  void steps(int n, const sensor_msgs::LaserScan& scan) {
    for (int i = 0; i < n; ++i) step(scan);
  }

  bool warned(const std::string& what) const {
    for (int i = 0; i < 60; ++i) {
      {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        for (const auto& w : g_rec.warnings)
          if (w.find(what) != std::string::npos) return true;
      }
      ros::WallDuration(0.05).sleep();
    }
    return false;
  }
  size_t numPoses() {
    std::lock_guard<std::mutex> l(mutex_);
    return poses_.size();
  }
  // Position error [m] plus heading error [rad] of the last graph_pose (infinity when there is none).
  double lastError() {
    ros::WallDuration(0.3).sleep();
    std::lock_guard<std::mutex> l(mutex_);
    if (poses_.empty()) return std::numeric_limits<double>::infinity();
    const auto& p = poses_.back().pose.pose;
    return std::hypot(p.position.x - robot_.x, p.position.y - robot_.y) +
           std::abs(graph_localizer::normalizeAngle(yawOf(p) - robot_.yaw));
  }
  bool allPosesFinite() {
    std::lock_guard<std::mutex> l(mutex_);
    for (const auto& p : poses_)
      if (!std::isfinite(p.pose.pose.position.x) || !std::isfinite(p.pose.pose.position.y) ||
          !std::isfinite(p.pose.pose.orientation.z) || !std::isfinite(p.pose.pose.orientation.w))
        return false;
    return true;
  }
  uint8_t lastState() {
    std::lock_guard<std::mutex> l(mutex_);
    return states_.empty() ? 255 : states_.back();
  }

  graph_localizer::Pose2 odom_offset;  // odom's origin in the map frame, inverted: odom = offset * map

 private:
  std::string name_;
  graph_localizer::Pose2 robot_;
  double t_;
  bim_map_server::OccupancyMap map_;
  ogm2pgbm::RayCaster caster_;
  sensor_msgs::LaserScan good_;
  ros::Publisher clock_, scans_;
  ros::Subscriber pose_sub_, status_sub_;
  tf2_ros::TransformBroadcaster tf_;
  std::mutex mutex_;
  std::vector<geometry_msgs::PoseWithCovarianceStamped> poses_;
  std::vector<uint8_t> states_;
};

// The building's pbstream: the fixture's, or one written here (removed at exit) when this test runs alone.
std::string buildingPbstream() {
  if (!g_dir.empty()) return g_dir + "/building.pbstream";
  struct Own {
    std::string path = "/tmp/graph_localizer_node_test_building_" + std::to_string(::getpid()) + ".pbstream";
    Own() {
      ogm2pgbm::writePbstream(ogm2pgbm::Ogm2PgbmPipeline(ogm2pgbm::Ogm2PgbmOptions{}).run(graph_localizer::test::building()).map,
                              path);
    }
    ~Own() { std::remove(path.c_str()); }
  };
  static const Own own;
  return own.path;
}

// Scans whose angle_increment is impossible (NaN, 0, or 1081 beams over 810 degrees) are skipped with a warning
// naming the problem, as GMCL does, and do not move the tracked pose (unchecked, 0 and 810 degrees moved it by 2 and
// 5 cm and NaN made Ceres log "Residuals or Jacobian values evaluating to Inf or NaN").
TEST(GraphLocalizerNode, AWrongAngleIncrementIsSkippedWithAWarning) {
  StandingRobot robot("bad4", graph_localizer::Pose2(4.0, 3.0, 0.3), 1900000000.0);
  ASSERT_TRUE(robot.start(buildingPbstream()));
  robot.steps(40, robot.good());
  ASSERT_LT(robot.lastError(), 0.05) << "not tracking before the bad scans";
  sensor_msgs::LaserScan nan_increment = robot.good(), zero_increment = robot.good(), wide = robot.good();
  nan_increment.angle_increment = std::numeric_limits<float>::quiet_NaN();
  zero_increment.angle_increment = 0.0f;
  wide.angle_increment *= 3.0f;
  for (const auto* scan : {&nan_increment, &zero_increment, &wide}) {
    robot.steps(20, *scan);
    robot.steps(5, robot.good());
  }
  EXPECT_TRUE(robot.warned("angle_increment")) << "no warning naming the angle_increment";
  EXPECT_TRUE(robot.allPosesFinite());
  EXPECT_LT(robot.lastError(), 0.05) << "the bad scans moved the pose";
  EXPECT_EQ(robot.lastState(), LocalizationStatus::TRACKING);
}

// Scans with negative ranges only are skipped with a warning; the laser's beam count changes (a driver set to half
// the resolution and back) without losing the pose; the odometry jumps (a glitch or a reset of the odometry frame
// while the robot stands still): from lost_timeout (2 s) + 2 s on, the localizer is back on the true pose or reports
// LOST (it does not keep publishing the jumped pose as tracked), and it is back on the true pose within 20 s.
TEST(GraphLocalizerNode, NegativeRangesBeamCountChangesAndOdometryJumpsAreSurvived) {
  StandingRobot robot("bad5", graph_localizer::Pose2(4.0, 3.0, 0.3), 2000000000.0);
  ASSERT_TRUE(robot.start(buildingPbstream()));
  robot.steps(40, robot.good());
  ASSERT_LT(robot.lastError(), 0.05) << "not tracking at the start";

  sensor_msgs::LaserScan negative = robot.good();
  std::fill(negative.ranges.begin(), negative.ranges.end(), -1.0f);
  const size_t before = robot.numPoses();
  robot.steps(10, negative);
  EXPECT_TRUE(robot.warned("has no valid return"));
  EXPECT_EQ(robot.numPoses(), before) << "a pose from scans with negative ranges only";

  sensor_msgs::LaserScan half = robot.good();
  half.ranges.clear();
  for (size_t i = 0; i < robot.good().ranges.size(); i += 2) half.ranges.push_back(robot.good().ranges[i]);
  half.angle_increment *= 2.0f;
  robot.steps(40, half);
  EXPECT_LT(robot.lastError(), 0.05) << "after 1081 -> 541 beams";
  robot.steps(40, robot.good());
  EXPECT_LT(robot.lastError(), 0.05) << "after 541 -> 1081 beams";

  // 0.5 m and 0.25 rad about the odometry origin in one step: the robot (4 m from it) seems to move about 1.5 m.
  robot.odom_offset = graph_localizer::Pose2(0.4, -0.3, 0.25);
  std::vector<std::pair<double, uint8_t>> seconds;  // (error, state) after each second of scans
  for (int second = 0; second < 20 && (seconds.empty() || seconds.back().first > 0.05); ++second) {
    robot.steps(40, robot.good());
    seconds.emplace_back(robot.lastError(), robot.lastState());
    std::printf("  %d s after the odometry jump: error %.3f, state %d\n", second + 1, seconds.back().first,
                seconds.back().second);
  }
  for (size_t k = 3; k < seconds.size(); ++k)
    EXPECT_TRUE(seconds[k].first < 0.05 || seconds[k].second == LocalizationStatus::LOST)
        << k + 1 << " s after the jump: tracking " << seconds[k].first << " off";
  EXPECT_LT(seconds.back().first, 0.05) << "not back on the true pose 20 s after the odometry jump";
  EXPECT_TRUE(robot.allPosesFinite());
  EXPECT_EQ(robot.lastState(), LocalizationStatus::TRACKING);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_graph_localizer_node");
  ros::NodeHandle nh;
  ros::Subscriber truth = nh.subscribe<geometry_msgs::PoseStamped>(
      "/ground_truth", 1000, boost::function<void(const geometry_msgs::PoseStamped::ConstPtr&)>([](const geometry_msgs::PoseStamped::ConstPtr& m) {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        g_rec.truth[m->header.stamp.toSec()] = m->pose;
      }));
  ros::Subscriber pose = nh.subscribe<geometry_msgs::PoseWithCovarianceStamped>(
      "/graph_pose", 1000,
      boost::function<void(const geometry_msgs::PoseWithCovarianceStamped::ConstPtr&)>([](const geometry_msgs::PoseWithCovarianceStamped::ConstPtr& m) {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        g_rec.estimate[m->header.stamp.toSec()] = m->pose.pose;
        g_rec.estimates_in_order.emplace_back(m->header.stamp.toSec(), m->pose.pose);
      }));
  ros::Subscriber status = nh.subscribe<LocalizationStatus>(
      "/graph_localizer/status", 100, boost::function<void(const LocalizationStatus::ConstPtr&)>([](const LocalizationStatus::ConstPtr& m) {
        std::lock_guard<std::mutex> l(g_rec.mutex);
        g_rec.states.push_back(m->state);
      }));
  ros::Subscriber rosout = nh.subscribe<rosgraph_msgs::Log>(
      "/rosout", 1000, boost::function<void(const rosgraph_msgs::Log::ConstPtr&)>([](const rosgraph_msgs::Log::ConstPtr& m) {
        if (m->level < rosgraph_msgs::Log::WARN) return;
        std::lock_guard<std::mutex> l(g_rec.mutex);
        g_rec.warnings.push_back(m->msg);
      }));
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  if (!g_dir.empty()) fs::remove_all(g_dir);
  return result;
}
