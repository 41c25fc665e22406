// A planar rigid transform (x, y, yaw) and its algebra: the pose type of the localizer core.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace graph_localizer {

inline double normalizeAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }
// A line's direction has no sign: the angle modulo pi, in (-pi/2, pi/2].
inline double normalizeLineAngle(double a) {
  double d = std::fmod(a, M_PI);
  if (d <= -M_PI / 2) d += M_PI;
  if (d > M_PI / 2) d -= M_PI;
  return d;
}

struct Pose2 {
  double x = 0.0, y = 0.0, yaw = 0.0;

  Pose2() = default;
  Pose2(double x_, double y_, double yaw_) : x(x_), y(y_), yaw(yaw_) {}

  // this * other: `other` expressed in this frame, mapped to the parent frame.
  Pose2 operator*(const Pose2& o) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * o.x - s * o.y, y + s * o.x + c * o.y, normalizeAngle(yaw + o.yaw)};
  }
  Eigen::Vector2d operator*(const Eigen::Vector2d& p) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  Pose2 inverse() const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {-c * x - s * y, s * x - c * y, normalizeAngle(-yaw)};
  }
  Eigen::Vector2d translation() const { return {x, y}; }
  // Motion from this pose to `to`, in this pose's frame.
  Pose2 between(const Pose2& to) const { return inverse() * to; }
  double distanceTo(const Pose2& o) const { return std::hypot(o.x - x, o.y - y); }
};

}  // namespace graph_localizer
