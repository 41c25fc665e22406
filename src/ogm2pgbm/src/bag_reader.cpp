#include "ogm2pgbm/bag_reader.h"

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ogm2pgbm {

namespace {

double yawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

// Sorted by time, one sample per stamp; throws naming the bag and topic when fewer than two remain.
TimedTrajectory trajectory(std::vector<TimedPose> samples, const std::string& bag, const std::string& what) {
  std::stable_sort(samples.begin(), samples.end(), [](const TimedPose& a, const TimedPose& b) { return a.t < b.t; });
  samples.erase(std::unique(samples.begin(), samples.end(), [](const TimedPose& a, const TimedPose& b) { return a.t == b.t; }),
                samples.end());
  if (samples.size() < 2) throw std::runtime_error(bag + ": fewer than two messages of " + what);
  return TimedTrajectory(std::move(samples));
}

}  // namespace

bool RecordedRun::at(const TimedTrajectory& trajectory, double t, Pose2D* pose) {
  if (!(t >= trajectory.startTime() && t <= trajectory.endTime())) return false;
  *pose = trajectory.at(t);
  return true;
}

RecordedRun readRecordedRun(const std::string& path, const RecordedRunTopics& topics) {
  std::vector<sensor_msgs::LaserScan> scans;
  std::vector<TimedPose> odom, truth;
  std::map<std::string, Pose2D> mounts;
  std::string base_frame = "base_link";
  try {
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Read);
    rosbag::View view(bag);
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      if (topic == topics.scan) {
        if (auto s = m.instantiate<sensor_msgs::LaserScan>()) scans.push_back(*s);
      } else if (topic == topics.odom) {
        if (auto o = m.instantiate<nav_msgs::Odometry>()) {
          const auto& p = o->pose.pose;
          odom.push_back({o->header.stamp.toSec(), {p.position.x, p.position.y, yawOf(p.orientation)}});
          if (!o->child_frame_id.empty()) base_frame = o->child_frame_id;
        }
      } else if (topic == topics.truth) {
        if (auto g = m.instantiate<geometry_msgs::PoseStamped>())
          truth.push_back({g->header.stamp.toSec(), {g->pose.position.x, g->pose.position.y, yawOf(g->pose.orientation)}});
      } else if (topic == "/tf_static") {
        if (auto tf = m.instantiate<tf2_msgs::TFMessage>())
          for (const auto& t : tf->transforms)
            mounts[t.child_frame_id] = {t.transform.translation.x, t.transform.translation.y, yawOf(t.transform.rotation)};
      }
    }
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  if (scans.empty()) throw std::runtime_error(path + ": no sensor_msgs/LaserScan on " + topics.scan);
  RecordedRun run{std::move(scans), trajectory(std::move(odom), path, "nav_msgs/Odometry on " + topics.odom),
                  trajectory(std::move(truth), path, "geometry_msgs/PoseStamped on " + topics.truth),
                  std::move(mounts), base_frame};
  return run;
}

}  // namespace ogm2pgbm
