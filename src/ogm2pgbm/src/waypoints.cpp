#include "ogm2pgbm/waypoints.h"

#include <cmath>

namespace ogm2pgbm {

namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

std::vector<Eigen::Vector2d> smooth(const std::vector<Eigen::Vector2d>& in, double window,
                                    const std::function<bool(double, double)>& valid) {
  if (in.size() < 3 || window <= 0.0) return in;
  // Window in points from the mean step length.
  double length = 0.0;
  for (size_t i = 1; i < in.size(); ++i) length += (in[i] - in[i - 1]).norm();
  const double step = length / (in.size() - 1);
  const int half = step > 0.0 ? static_cast<int>(window / step / 2.0) : 0;
  if (half <= 0) return in;
  // Prefix sums make the moving average O(n).
  std::vector<Eigen::Vector2d> prefix(in.size() + 1, Eigen::Vector2d::Zero());
  for (size_t i = 0; i < in.size(); ++i) prefix[i + 1] = prefix[i] + in[i];
  std::vector<Eigen::Vector2d> out(in.size());
  const int n = static_cast<int>(in.size());
  for (int i = 0; i < n; ++i) {
    const int h = std::min({half, i, n - 1 - i});  // shrink at the ends so they stay put
    const Eigen::Vector2d mean = (prefix[i + h + 1] - prefix[i - h]) / (2 * h + 1);
    out[i] = (!valid || valid(mean.x(), mean.y())) ? mean : in[i];
  }
  return out;
}

}  // namespace

std::vector<Pose2D> decimateByDistance(const std::vector<Eigen::Vector2d>& polyline, const WaypointOptions& options,
                                       const std::function<bool(double, double)>& valid) {
  std::vector<Pose2D> out;
  if (polyline.empty()) return out;
  const std::vector<Eigen::Vector2d> pts = smooth(polyline, options.smoothing_window, valid);

  // Sample positions every `spacing` m of arc length.
  std::vector<Eigen::Vector2d> samples{pts.front()};
  double carried = 0.0;
  for (size_t i = 1; i < pts.size(); ++i) {
    const Eigen::Vector2d a = pts[i - 1], b = pts[i];
    const double seg = (b - a).norm();
    double t = options.spacing - carried;
    while (t <= seg) {
      samples.push_back(a + (b - a) * (t / seg));
      t += options.spacing;
    }
    carried = seg - (t - options.spacing);
  }
  if ((pts.back() - samples.back()).norm() > 0.25 * options.spacing) samples.push_back(pts.back());

  // Headings: along the next sample (the last pose keeps the previous heading).
  std::vector<double> yaw(samples.size(), 0.0);
  for (size_t i = 0; i + 1 < samples.size(); ++i) {
    const Eigen::Vector2d d = samples[i + 1] - samples[i];
    yaw[i] = std::atan2(d.y(), d.x());
  }
  if (samples.size() >= 2) yaw.back() = yaw[yaw.size() - 2];

  // Pose i faces the way it is about to move. Small heading changes happen while moving; a large one
  // (beyond max_yaw_step) is an in-place rotation on arrival, sampled every max_yaw_step.
  out.push_back({samples[0].x(), samples[0].y(), yaw[0]});
  for (size_t i = 1; i < samples.size(); ++i) {
    const double from = out.back().yaw;
    const double turn = wrap(yaw[i] - from);
    if (options.max_yaw_step > 0.0 && std::abs(turn) > options.max_yaw_step) {
      out.push_back({samples[i].x(), samples[i].y(), from});
      const int steps = static_cast<int>(std::ceil(std::abs(turn) / options.max_yaw_step)) - 1;
      for (int k = 1; k <= steps; ++k)
        out.push_back({samples[i].x(), samples[i].y(), wrap(from + turn * k / (steps + 1))});
    }
    out.push_back({samples[i].x(), samples[i].y(), yaw[i]});
  }
  return out;
}

}  // namespace ogm2pgbm
