// Writes simulated sensor data as a ROS 1 bag: /scan, /odom, /tf, /tf_static and /ground_truth.
#pragma once

#include <ros/time.h>

#include <memory>
#include <string>
#include <vector>

#include "ogm2pgbm/ray_caster.h"
#include "ogm2pgbm/waypoints.h"

namespace rosbag {
class Bag;
}

namespace ogm2pgbm {

struct BagFrames {
  std::string map = "map";
  std::string odom = "odom";
  std::string base = "base_link";
  std::string laser = "laser";
  // Laser mounting on the base [m, m, rad; m above base_link].
  double laser_x = 0.0, laser_y = 0.0, laser_yaw = 0.0, laser_z = 0.0;
};

// Streams messages into `path` through a temporary file renamed on close(), so a failed run leaves no
// partial bag.
class SimulatedBagWriter {
 public:
  SimulatedBagWriter(const std::string& path, const BagFrames& frames);
  ~SimulatedBagWriter();  // removes the temporary file if close() was not reached
  SimulatedBagWriter(const SimulatedBagWriter&) = delete;
  SimulatedBagWriter& operator=(const SimulatedBagWriter&) = delete;

  void writeStaticTransforms(const ros::Time& stamp);
  // `ranges` in beam order, written as given. `scan_time`: seconds between scans; `time_increment`: seconds
  // between beams of a sweep (0: the scan is instantaneous; the stamp is the first beam's time).
  void writeScan(const ros::Time& stamp, const LaserSpec& spec, const std::vector<float>& ranges, double scan_time,
                 double time_increment);
  void writeOdometry(const ros::Time& stamp, const Pose2D& odom, double vx, double vyaw);
  void writeGroundTruth(const ros::Time& stamp, const Pose2D& truth);
  void close();

  const std::string& path() const { return path_; }

 private:
  std::string path_, tmp_;
  BagFrames frames_;
  std::unique_ptr<rosbag::Bag> bag_;
  uint32_t scan_seq_ = 0;
  bool closed_ = false;
};

// Ranges of a ray-cast scan as a LaserScan would carry them (no return -> +Inf).
std::vector<float> toLaserRanges(const std::vector<RayResult>& rays, const LaserSpec& spec);

}  // namespace ogm2pgbm
