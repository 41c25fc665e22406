#include "graph_localizer/scan_to_scan_matcher.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace graph_localizer {

// A uniform grid over the reference's points (cells at least the pairing distance and the normal radius, so
// a point's neighbours lie in its 3 x 3 cells), stored compactly: each cell's points are a slice of one array.
struct ScanReference::Grid {
  double cell = 0.3, x0 = 0.0, y0 = 0.0;
  int nx = 0, ny = 0;
  std::vector<int> start, index;
  bool cellOf(const Eigen::Vector2d& p, int* cx, int* cy) const {
    const double fx = (p.x() - x0) / cell, fy = (p.y() - y0) / cell;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < nx && fy < ny)) return false;
    *cx = static_cast<int>(fx), *cy = static_cast<int>(fy);
    return true;
  }
  // Calls f(i) for every point in the 3 x 3 cells around p.
  template <class F>
  void around(const Eigen::Vector2d& p, F&& f) const {
    int cx, cy;
    if (!cellOf(p, &cx, &cy)) return;
    for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y) {
      const int row = y * nx;
      const int a = start[row + std::max(0, cx - 1)], b = start[row + std::min(nx - 1, cx + 1) + 1];
      for (int k = a; k < b; ++k) f(index[k]);
    }
  }
};

ScanReference::ScanReference(const std::vector<Eigen::Vector2d>& points, const ScanToScanMatcherOptions& options)
    : options_(options), grid_(new Grid) {
  for (const auto& p : points)
    if (p.allFinite()) points_.push_back(p);
  normals_.assign(points_.size(), Eigen::Vector2d::Zero());
  has_normal_.assign(points_.size(), false);
  if (points_.empty()) return;
  Grid& t = *grid_;
  t.cell = std::max({options_.max_correspondence_distance, options_.final_correspondence_distance, options_.normal_radius, 0.01});
  Eigen::Vector2d lo = points_.front(), hi = points_.front();
  for (const auto& p : points_) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  t.x0 = lo.x() - t.cell, t.y0 = lo.y() - t.cell;
  t.nx = static_cast<int>((hi.x() - t.x0) / t.cell) + 2;
  t.ny = static_cast<int>((hi.y() - t.y0) / t.cell) + 2;
  std::vector<int> cell_of(points_.size());
  t.start.assign(static_cast<size_t>(t.nx) * t.ny + 1, 0);
  for (size_t i = 0; i < points_.size(); ++i) {
    int cx = 0, cy = 0;
    t.cellOf(points_[i], &cx, &cy);
    cell_of[i] = cy * t.nx + cx;
    ++t.start[cell_of[i] + 1];
  }
  for (size_t c = 1; c < t.start.size(); ++c) t.start[c] += t.start[c - 1];
  t.index.resize(points_.size());
  std::vector<int> fill(t.start.begin(), t.start.end() - 1);
  for (size_t i = 0; i < points_.size(); ++i) t.index[fill[cell_of[i]]++] = static_cast<int>(i);

  // Normals: the smallest principal direction of each point's neighbours within normal_radius; a
  // neighbourhood that is not flat (a corner, a chair's legs) gets none and pairs with nothing.
  const double r2 = options_.normal_radius * options_.normal_radius;
  for (size_t i = 0; i < points_.size(); ++i) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    Eigen::Matrix2d sq = Eigen::Matrix2d::Zero();
    int n = 0;
    t.around(points_[i], [&](int j) {
      const Eigen::Vector2d d = points_[j] - points_[i];
      if (d.squaredNorm() > r2) return;
      sum += d, sq += d * d.transpose(), ++n;
    });
    if (n < 3) continue;
    const Eigen::Vector2d mean = sum / n;
    const Eigen::Matrix2d cov = sq / n - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d ev = es.eigenvalues();  // ascending
    if (!(ev(1) > 0.0) || ev(0) > options_.max_planarity * ev(1)) continue;
    normals_[i] = es.eigenvectors().col(0).normalized();
    has_normal_[i] = true;
  }
}

ScanReference::~ScanReference() = default;

ScanToScanMatch ScanReference::match(const std::vector<Eigen::Vector2d>& query, const Pose2& guess) const {
  ScanToScanMatch out;
  if (points_.size() < 3 || query.empty()) return out;
  // Evenly thinned query (deterministic).
  std::vector<Eigen::Vector2d> q;
  const size_t want = static_cast<size_t>(std::max(1, options_.max_query_points));
  if (query.size() <= want) {
    q = query;
  } else {
    q.reserve(want);
    for (size_t i = 0; i < want; ++i) q.push_back(query[i * query.size() / want]);
  }

  double x = guess.x, y = guess.y, th = guess.yaw;
  const int iterations = std::max(1, options_.max_iterations);
  const double c2 = options_.loss_scale * options_.loss_scale;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  int pairs = 0;
  double sum_e2 = 0.0;
  for (int it = 0; it < iterations; ++it) {
    // The pairing distance shrinks from the first to the final one (x0.7 per iteration), then stays.
    const double dmax = std::max(options_.final_correspondence_distance,
                                 options_.max_correspondence_distance * std::pow(0.7, it));
    const double c = std::cos(th), s = std::sin(th);
    h.setZero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    pairs = 0;
    sum_e2 = 0.0;
    for (const auto& p : q) {
      const Eigen::Vector2d w(x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y());
      int best = -1;
      double best_d2 = dmax * dmax;
      grid_->around(w, [&](int j) {
        const double d2 = (points_[j] - w).squaredNorm();
        if (d2 <= best_d2) best_d2 = d2, best = j;
      });
      if (best < 0 || !has_normal_[best]) continue;
      const Eigen::Vector2d& n = normals_[best];
      const double e = n.dot(w - points_[best]);
      // d(w)/d(th) = the rotated point turned by 90 degrees.
      const Eigen::Vector2d dw(-s * p.x() - c * p.y(), c * p.x() - s * p.y());
      const Eigen::Vector3d j(n.x(), n.y(), n.dot(dw));
      const double wgt = 1.0 / (1.0 + e * e / c2);  // Cauchy (IRLS)
      h += wgt * j * j.transpose();
      g += wgt * j * e;
      ++pairs;
      sum_e2 += e * e;
    }
    if (pairs < std::max(3, options_.min_pairs)) return out;
    const Eigen::Matrix3d hr = h + Eigen::Matrix3d::Identity() * 1e-9;
    const Eigen::Vector3d step = -hr.ldlt().solve(g);
    if (!step.allFinite()) return out;
    x += step(0), y += step(1), th = normalizeAngle(th + step(2));
    if (step.head<2>().norm() < 1e-5 && std::abs(step(2)) < 1e-5 && dmax <= options_.final_correspondence_distance) break;
  }
  if (pairs < static_cast<int>(options_.min_inlier_fraction * q.size())) return out;
  out.ok = true;
  out.relative = Pose2(x, y, th);
  out.pairs = pairs;
  out.rms = std::sqrt(sum_e2 / pairs);
  out.information = h / (options_.point_sigma * options_.point_sigma);
  return out;
}

}  // namespace graph_localizer
