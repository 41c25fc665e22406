// Time and odometry along a known trajectory: the motion model shared by the map builder's rosbag output
// and the bench's robot simulator.
#pragma once

#include <cstdint>
#include <vector>

#include "ogm2pgbm/waypoints.h"

namespace ogm2pgbm {

// Times [s] at which a robot driving at `speed` [m/s] and turning at `angular_speed` [rad/s] reaches each
// pose, starting at `start_time`; a jump longer than `max_jump` [m] (between free-space parts) takes `jump_time`.
std::vector<double> timesAlongPath(const std::vector<Pose2D>& poses, double speed, double angular_speed,
                                   double start_time, double max_jump = 1.0, double jump_time = 1.0);

// Wheel odometry with drift: each relative motion (rotation, translation, rotation) is perturbed with
// zero-mean Gaussian noise whose standard deviations grow with the motion, as in the odometry motion model
// of Thrun et al. (Probabilistic Robotics, 5.4) and AMCL's odom_alpha1..4. Seeded: the same input and seed
// give the same drift.
struct OdometryNoise {
  double alpha1 = 0.0;  // rotation noise from rotation   [rad/rad]
  double alpha2 = 0.0;  // rotation noise from translation [rad/m]
  double alpha3 = 0.0;  // translation noise from translation [m/m]
  double alpha4 = 0.0;  // translation noise from rotation [m/rad]
  uint64_t seed = 1;
};

// Odometry poses (in the odom frame, starting at the first true pose) for a sequence of true poses.
std::vector<Pose2D> simulateOdometry(const std::vector<Pose2D>& truth, const OdometryNoise& noise);

}  // namespace ogm2pgbm
