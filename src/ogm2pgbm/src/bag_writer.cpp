#include "ogm2pgbm/bag_writer.h"

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

namespace ogm2pgbm {

namespace {

geometry_msgs::Quaternion yawToQuaternion(double yaw) {
  geometry_msgs::Quaternion q;
  q.z = std::sin(yaw / 2.0);
  q.w = std::cos(yaw / 2.0);
  return q;
}

geometry_msgs::TransformStamped transform(const ros::Time& stamp, const std::string& parent, const std::string& child,
                                          double x, double y, double yaw, double z = 0.0) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = x;
  t.transform.translation.y = y;
  t.transform.translation.z = z;
  t.transform.rotation = yawToQuaternion(yaw);
  return t;
}

}  // namespace

SimulatedBagWriter::SimulatedBagWriter(const std::string& path, const BagFrames& frames)
    : path_(path), tmp_(path + ".tmp" + std::to_string(::getpid()) + ".bag"), frames_(frames), bag_(new rosbag::Bag) {
  try {
    bag_->open(tmp_, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot write bag '" + path + "': " + e.what());
  }
}

SimulatedBagWriter::~SimulatedBagWriter() {
  if (!closed_) {
    try {
      bag_->close();
    } catch (...) {
    }
    std::remove(tmp_.c_str());
  }
}

void SimulatedBagWriter::writeStaticTransforms(const ros::Time& stamp) {
  tf2_msgs::TFMessage msg;
  msg.transforms.push_back(transform(stamp, frames_.base, frames_.laser, frames_.laser_x, frames_.laser_y, frames_.laser_yaw, frames_.laser_z));
  // Latched, as robot_state_publisher and static_transform_publisher publish it (and `rosbag record` records
  // it): `rosbag play` then latches it too, so a node started or restarted during the playback still gets the
  // laser's mounting.
  // A connection header given to rosbag is stored as is: it needs the type, md5sum and definition too.
  const auto header = boost::make_shared<ros::M_string>();
  (*header)["type"] = ros::message_traits::datatype(msg);
  (*header)["md5sum"] = ros::message_traits::md5sum(msg);
  (*header)["message_definition"] = ros::message_traits::definition(msg);
  (*header)["callerid"] = "/simulate_run";
  (*header)["latching"] = "1";
  bag_->write("/tf_static", stamp, msg, header);
}

void SimulatedBagWriter::writeScan(const ros::Time& stamp, const LaserSpec& spec, const std::vector<float>& ranges,
                                   double scan_time, double time_increment) {
  sensor_msgs::LaserScan scan;
  scan.header.stamp = stamp;
  scan.header.frame_id = frames_.laser;
  scan.header.seq = scan_seq_++;
  scan.angle_min = static_cast<float>(spec.angle_min);
  scan.angle_increment = static_cast<float>(spec.angle_increment);
  scan.angle_max = static_cast<float>(spec.angle_min + spec.angle_increment * (spec.num_beams - 1));
  scan.range_min = static_cast<float>(spec.range_min);
  scan.range_max = static_cast<float>(spec.range_max);
  scan.scan_time = static_cast<float>(scan_time);
  scan.time_increment = static_cast<float>(time_increment);
  scan.ranges = ranges;
  bag_->write("/scan", stamp, scan);
}

void SimulatedBagWriter::writeOdometry(const ros::Time& stamp, const Pose2D& odom, double vx, double vyaw) {
  nav_msgs::Odometry o;
  o.header.stamp = stamp;
  o.header.frame_id = frames_.odom;
  o.child_frame_id = frames_.base;
  o.pose.pose.position.x = odom.x;
  o.pose.pose.position.y = odom.y;
  o.pose.pose.orientation = yawToQuaternion(odom.yaw);
  o.twist.twist.linear.x = vx;
  o.twist.twist.angular.z = vyaw;
  bag_->write("/odom", stamp, o);
  tf2_msgs::TFMessage tf;
  tf.transforms.push_back(transform(stamp, frames_.odom, frames_.base, odom.x, odom.y, odom.yaw));
  bag_->write("/tf", stamp, tf);
}

void SimulatedBagWriter::writeGroundTruth(const ros::Time& stamp, const Pose2D& truth) {
  geometry_msgs::PoseStamped p;
  p.header.stamp = stamp;
  p.header.frame_id = frames_.map;
  p.pose.position.x = truth.x;
  p.pose.position.y = truth.y;
  p.pose.orientation = yawToQuaternion(truth.yaw);
  bag_->write("/ground_truth", stamp, p);
}

void SimulatedBagWriter::close() {
  if (closed_) return;
  bag_->close();
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) {
    std::remove(tmp_.c_str());
    throw std::runtime_error("cannot write bag '" + path_ + "': " + ec.message());
  }
  closed_ = true;
}

std::vector<float> toLaserRanges(const std::vector<RayResult>& rays, const LaserSpec& spec) {
  std::vector<float> out(rays.size());
  for (size_t i = 0; i < rays.size(); ++i)
    out[i] = rays[i].hit() && rays[i].range >= spec.range_min && rays[i].range <= spec.range_max
                 ? static_cast<float>(rays[i].range)
                 : std::numeric_limits<float>::infinity();
  return out;
}

}  // namespace ogm2pgbm
