#include "graph_localizer/scan_lines.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace graph_localizer {

namespace {

// Running least-squares line through a growing set of points.
struct LineFit {
  int n = 0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sum_sq = Eigen::Matrix2d::Zero();
  void add(const Eigen::Vector2d& p) {
    ++n;
    sum += p;
    sum_sq += p * p.transpose();
  }
  Eigen::Vector2d centroid() const { return sum / n; }
  Eigen::Matrix2d scatter() const {
    const Eigen::Vector2d c = centroid();
    return sum_sq - n * c * c.transpose();
  }
  // Perpendicular distance of `p` from the fitted line (needs n >= 2); the principal axis in closed form.
  double distance(const Eigen::Vector2d& p) const {
    const Eigen::Matrix2d s = scatter();
    const double a = 0.5 * std::atan2(2.0 * s(0, 1), s(0, 0) - s(1, 1));
    return std::abs(Eigen::Vector2d(-std::sin(a), std::cos(a)).dot(p - centroid()));
  }
};

}  // namespace

std::vector<ScanLine> extractScanLines(const std::vector<Eigen::Vector2d>& points, const LineExtractionOptions& o) {
  std::vector<std::pair<double, size_t>> bearing;
  bearing.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    if (points[i].allFinite()) bearing.emplace_back(std::atan2(points[i].y(), points[i].x()), i);
  std::sort(bearing.begin(), bearing.end());
  std::vector<Eigen::Vector2d> sorted;
  sorted.reserve(points.size());
  for (const auto& b : bearing) sorted.push_back(points[b.second]);
  std::vector<ScanLine> lines;
  auto emit = [&](size_t begin, size_t end, const LineFit& fit) {
    if (fit.n < o.min_points) return;
    const double length = (sorted[end - 1] - sorted[begin]).norm();
    if (length < o.min_length) return;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(fit.scatter());
    const Eigen::Vector2d dir = es.eigenvectors().col(1);
    const double lambda_min = std::max(0.0, es.eigenvalues()(0)), lambda_max = es.eigenvalues()(1);
    // Total least squares: var(direction) = sigma^2 / sum of squared spreads along the line.
    const double sigma2 = std::max(o.point_sigma_floor * o.point_sigma_floor, lambda_min / std::max(1, fit.n - 2));
    ScanLine l;
    l.centroid = fit.centroid();
    l.direction = normalizeLineAngle(std::atan2(dir.y(), dir.x()));
    l.direction_sigma = std::sqrt(sigma2 / std::max(lambda_max, 1e-12));
    l.length = length;
    l.points = fit.n;
    lines.push_back(l);
  };
  size_t begin = 0, last = 0;  // first and last point of the current line
  LineFit fit;
  auto on_line = [&](size_t i) { return fit.n < 4 || fit.distance(sorted[i]) <= o.max_deviation; };
  for (size_t i = 0; i < sorted.size(); ++i) {
    const bool joins = fit.n > 0 && (sorted[i] - sorted[last]).norm() <= o.max_gap * static_cast<double>(i - last) && on_line(i);
    // One stray point (range noise, a thin object in front of the wall) does not end a line if the next
    // point continues it: it is left out.
    if (fit.n > 0 && !joins && i + 1 < sorted.size() && (sorted[i + 1] - sorted[last]).norm() <= 2.0 * o.max_gap &&
        on_line(i + 1))
      continue;
    if (fit.n > 0 && !joins) {
      emit(begin, last + 1, fit);
      fit = LineFit();
      begin = i;
    }
    fit.add(sorted[i]);
    last = i;
  }
  if (fit.n > 0) emit(begin, last + 1, fit);
  return lines;
}

}  // namespace graph_localizer
