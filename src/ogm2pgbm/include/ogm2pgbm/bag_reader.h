// Reads a robot run back from a bag (the counterpart of bag_writer.h; also a real robot's bag with odometry
// and a ground-truth topic): the scans, the odometry and ground-truth trajectories, the sensor mounts.
// What the offline replay tools (gmcl_replay, graph_localizer_replay) run the localizer cores on.
#pragma once

#include <sensor_msgs/LaserScan.h>

#include <map>
#include <string>
#include <vector>

#include "ogm2pgbm/run_simulator.h"

namespace ogm2pgbm {

struct RecordedRunTopics {
  std::string scan = "/scan";
  std::string odom = "/odom";            // nav_msgs/Odometry
  std::string truth = "/ground_truth";   // geometry_msgs/PoseStamped
};

struct RecordedRun {
  std::vector<sensor_msgs::LaserScan> scans;  // in bag order
  TimedTrajectory odom;                        // odom -> base pose over time
  TimedTrajectory truth;                       // map -> base pose over time
  std::map<std::string, Pose2D> mounts;        // /tf_static: child frame -> pose in its parent
  std::string base_frame = "base_link";        // the odometry's child frame

  // Pose of a trajectory at `t`, false outside its time span (no extrapolation).
  static bool at(const TimedTrajectory& trajectory, double t, Pose2D* pose);
};

// Throws std::runtime_error naming the bag when it cannot be read or lacks scans, odometry (2 messages) or
// ground truth (2 messages). Messages with the same stamp as their predecessor are dropped.
RecordedRun readRecordedRun(const std::string& path, const RecordedRunTopics& topics = {});

}  // namespace ogm2pgbm
