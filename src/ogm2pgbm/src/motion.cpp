#include "ogm2pgbm/motion.h"

#include <cmath>
#include <random>

namespace ogm2pgbm {

namespace {
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

std::vector<double> timesAlongPath(const std::vector<Pose2D>& poses, double speed, double angular_speed,
                                   double start_time, double max_jump, double jump_time) {
  std::vector<double> t(poses.size(), start_time);
  for (size_t i = 1; i < poses.size(); ++i) {
    const double d = std::hypot(poses[i].x - poses[i - 1].x, poses[i].y - poses[i - 1].y);
    const double r = std::abs(wrap(poses[i].yaw - poses[i - 1].yaw));
    const double dt = d > max_jump ? jump_time : std::max(d / speed, r / angular_speed);
    t[i] = t[i - 1] + std::max(dt, 1e-3);
  }
  return t;
}

std::vector<Pose2D> simulateOdometry(const std::vector<Pose2D>& truth, const OdometryNoise& noise) {
  std::vector<Pose2D> odom;
  if (truth.empty()) return odom;
  std::mt19937_64 rng(noise.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  odom.push_back(truth.front());
  for (size_t i = 1; i < truth.size(); ++i) {
    const Pose2D& a = truth[i - 1];
    const Pose2D& b = truth[i];
    // Decompose the true motion into rotate - translate - rotate.
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double trans = std::hypot(dx, dy);
    const double rot1 = trans > 1e-6 ? wrap(std::atan2(dy, dx) - a.yaw) : 0.0;
    const double rot2 = wrap(b.yaw - a.yaw - rot1);
    // Backwards motion is a small rotation plus negative translation, not a half turn.
    const bool backwards = std::abs(rot1) > M_PI / 2;
    const double r1 = backwards ? wrap(rot1 - M_PI) : rot1;
    const double r2 = backwards ? wrap(rot2 - M_PI) : rot2;
    const double s_r1 = std::sqrt(noise.alpha1 * r1 * r1 + noise.alpha2 * trans * trans);
    const double s_t = std::sqrt(noise.alpha3 * trans * trans + noise.alpha4 * (r1 * r1 + r2 * r2));
    const double s_r2 = std::sqrt(noise.alpha1 * r2 * r2 + noise.alpha2 * trans * trans);
    const double nr1 = r1 + s_r1 * gauss(rng);
    const double nt = (backwards ? -trans : trans) + s_t * gauss(rng);
    const double nr2 = r2 + s_r2 * gauss(rng);
    const Pose2D& p = odom.back();
    Pose2D q;
    q.x = p.x + nt * std::cos(p.yaw + nr1);
    q.y = p.y + nt * std::sin(p.yaw + nr1);
    q.yaw = wrap(p.yaw + nr1 + nr2);
    odom.push_back(q);
  }
  return odom;
}

}  // namespace ogm2pgbm
