#include "graph_localizer/transform_smoother.h"

#include <algorithm>
#include <cmath>

namespace graph_localizer {

Pose2 TransformSmoother::step(const Pose2& robot_in_map, const Pose2& odom, double dt) {
  if (!initialized_) {
    reset(robot_in_map * odom.inverse());
    return current_;
  }
  const Pose2 target = robot_in_map;
  Pose2 robot = current_ * odom;
  dt = std::clamp(dt, 0.0, 1.0);
  const double max_t = std::max(options_.min_step, options_.max_translation_rate * dt);
  const double max_r = std::max(options_.min_rotation_step, options_.max_rotation_rate * dt);
  const double dx = target.x - robot.x, dy = target.y - robot.y;
  const double d = std::hypot(dx, dy);
  const double k = d > max_t ? max_t / d : 1.0;
  const double dyaw = normalizeAngle(target.yaw - robot.yaw);
  robot.x += k * dx;
  robot.y += k * dy;
  robot.yaw = normalizeAngle(robot.yaw + std::clamp(dyaw, -max_r, max_r));
  current_ = robot * odom.inverse();
  return current_;
}

}  // namespace graph_localizer
