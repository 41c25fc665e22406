#include "graph_localizer/ceres_scan_matcher.h"

#include <ceres/ceres.h>

#include <cmath>

namespace graph_localizer {

namespace {

// Residual i: signed distance of scan point i, transformed by the pose, in the grid.
class SignedDistanceCost {
 public:
  SignedDistanceCost(const MatchingGrid& grid, const std::vector<Eigen::Vector2d>& points, double scale)
      : grid_(grid), points_(points), scale_(scale) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const T c = ceres::cos(pose[2]), s = ceres::sin(pose[2]);
    const Pose2& g = grid_.worldToGrid();
    const double gc = std::cos(g.yaw), gs = std::sin(g.yaw);
    for (size_t i = 0; i < points_.size(); ++i) {
      const T wx = pose[0] + c * points_[i].x() - s * points_[i].y();
      const T wy = pose[1] + s * points_[i].x() + c * points_[i].y();
      const T gx = g.x + gc * wx - gs * wy;
      const T gy = g.y + gs * wx + gc * wy;
      residual[i] = scale_ * grid_.signedDistance(gx, gy);
    }
    return true;
  }

 private:
  const MatchingGrid& grid_;
  const std::vector<Eigen::Vector2d>& points_;
  const double scale_;
};

// Pull towards the prior pose.
class PriorCost {
 public:
  PriorCost(const Pose2& prior, double wt, double wr) : prior_(prior), wt_(wt), wr_(wr) {}
  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    residual[0] = wt_ * (pose[0] - prior_.x);
    residual[1] = wt_ * (pose[1] - prior_.y);
    // Heading difference wrapped to (-pi, pi].
    const T d = pose[2] - prior_.yaw;
    residual[2] = wr_ * ceres::atan2(ceres::sin(d), ceres::cos(d));
    return true;
  }

 private:
  Pose2 prior_;
  double wt_, wr_;
};

// Heading residual of one scan line against the direction of the wall it lies on (sign-free: modulo pi).
class LineDirectionCost {
 public:
  LineDirectionCost(double line_direction, double wall_direction, double weight)
      : line_(line_direction), wall_(wall_direction), weight_(weight) {}
  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const T d = pose[2] + line_ - wall_;
    residual[0] = weight_ * 0.5 * ceres::atan2(ceres::sin(2.0 * d), ceres::cos(2.0 * d));
    return true;
  }

 private:
  double line_, wall_, weight_;
};

}  // namespace

double CeresScanMatcher::informationToCost(double n) const {
  return options_.point_sigma * options_.point_sigma / std::min(n, options_.max_independent_points);
}

ScanMatch CeresScanMatcher::match(const Pose2& prior, const Pose2& initial, const std::vector<Eigen::Vector2d>& points,
                                  const std::vector<MatchTarget>& targets, const std::vector<ScanLine>* lines,
                                  const MatchingGrid* directions) const {
  ScanMatch out;
  out.pose = initial;
  if (points.empty() || targets.empty()) return out;
  double pose[3] = {initial.x, initial.y, initial.yaw};
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  const double n = static_cast<double>(points.size());
  for (const auto& t : targets) {
    auto* cost = new ceres::AutoDiffCostFunction<SignedDistanceCost, ceres::DYNAMIC, 3>(
        new SignedDistanceCost(*t.grid, points, options_.occupied_space_weight * t.weight / std::sqrt(n)),
        static_cast<int>(points.size()));
    problem.AddResidualBlock(cost, nullptr, pose);
  }
  // Ceres weighs the points' squared distances by weight^2 / n; in information units (min(1, cap / n) / sigma^2
  // per point) that is a factor sigma^2 / cap, the same factor for the line residuals.
  const double info_to_cost = std::sqrt(informationToCost(n)) * options_.occupied_space_weight * options_.line_weight;
  double line_information = 0.0;
  if (lines && options_.line_weight > 0.0) {
    const MatchingGrid& grid = directions ? *directions : *targets.front().grid;
    for (const ScanLine& l : *lines) {
      const Eigen::Vector2d c = initial * l.centroid;
      // The map's direction where it is clearest along the line's middle 80 %.
      const Eigen::Vector2d half = Eigen::Rotation2Dd(initial.yaw + l.direction) * Eigen::Vector2d(0.4 * l.length, 0.0);
      double wall = 0.0, coherence = 0.0;
      if (!grid.wallDirectionAlong(c - half, c + half, &wall, &coherence)) continue;
      if (coherence < options_.line_min_coherence) continue;
      if (grid.wallDistanceAt(c) > options_.line_max_wall_distance) continue;
      ++out.lines_near_walls;
      if (std::abs(normalizeLineAngle(initial.yaw + l.direction - wall)) > options_.line_max_angle) continue;
      const double sigma = std::hypot(l.direction_sigma, options_.line_direction_sigma_floor);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LineDirectionCost, 1, 3>(
                                   new LineDirectionCost(l.direction, wall, info_to_cost / sigma)),
                               new ceres::CauchyLoss(options_.line_loss_scale * info_to_cost), pose);
      line_information += 1.0 / (sigma * sigma);
      ++out.lines_used;
    }
  }
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 3, 3>(
                               new PriorCost(prior, options_.translation_weight, options_.rotation_weight)),
                           nullptr, pose);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options_.max_num_iterations;
  so.function_tolerance = options_.function_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  out.pose = Pose2(pose[0], pose[1], normalizeAngle(pose[2]));
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.converged = summary.termination_type == ceres::CONVERGENCE;

  // Information of the scan term: J^T J of the unscaled point residuals over the point noise, capped at the
  // information of max_independent_points points (neighbouring points on one wall are not independent).
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  for (const auto& t : targets) {
    SignedDistanceCost unscaled(*t.grid, points, 1.0);
    using Jet = ceres::Jet<double, 3>;
    Jet p[3] = {Jet(pose[0], 0), Jet(pose[1], 1), Jet(pose[2], 2)};
    std::vector<Jet> r(points.size());
    unscaled(p, r.data());
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (const auto& ri : r) h += ri.v * ri.v.transpose();
    jtj += t.weight * t.weight * h;
  }
  const double scale = std::min(1.0, options_.max_independent_points / n);
  out.information = scale * jtj / (options_.point_sigma * options_.point_sigma);
  out.information(2, 2) += options_.line_weight * options_.line_weight * line_information;
  return out;
}

}  // namespace graph_localizer
