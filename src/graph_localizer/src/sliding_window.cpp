#include "graph_localizer/sliding_window.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <cmath>

namespace graph_localizer {

namespace {

template <typename T>
T wrap(const T& a) {
  return ceres::atan2(ceres::sin(a), ceres::cos(a));
}

// Relative motion between two consecutive nodes equals the odometry's, weighted by its uncertainty.
class OdometryEdge {
 public:
  OdometryEdge(const Pose2& delta, double sigma_t, double sigma_r) : delta_(delta), wt_(1.0 / sigma_t), wr_(1.0 / sigma_r) {}
  template <typename T>
  bool operator()(const T* const a, const T* const b, T* r) const {
    const T c = ceres::cos(a[2]), s = ceres::sin(a[2]);
    const T dx = b[0] - a[0], dy = b[1] - a[1];
    r[0] = wt_ * (c * dx + s * dy - delta_.x);
    r[1] = wt_ * (-s * dx + c * dy - delta_.y);
    r[2] = wr_ * wrap(T(b[2] - a[2] - delta_.yaw));
    return true;
  }

 private:
  Pose2 delta_;
  double wt_, wr_;
};

// The node at submap_pose * relative_pose, whitened by the square root of the information.
class MatchEdge {
 public:
  MatchEdge(const Pose2& measured, const Eigen::Matrix3d& sqrt_information) : z_(measured), l_(sqrt_information) {}
  template <typename T>
  bool operator()(const T* const x, T* r) const {
    const T e[3] = {x[0] - z_.x, x[1] - z_.y, wrap(T(x[2] - z_.yaw))};
    for (int i = 0; i < 3; ++i) r[i] = l_(i, 0) * e[0] + l_(i, 1) * e[1] + l_(i, 2) * e[2];
    return true;
  }

 private:
  Pose2 z_;
  Eigen::Matrix3d l_;
};

Eigen::Matrix3d sqrtInformation(const Eigen::Matrix3d& information) {
  // Symmetric square root via eigen decomposition (handles rank-deficient information from degenerate scans).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (information + information.transpose()));
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

void SlidingWindow::setAnchorCovariance(const Eigen::Matrix3d& covariance) {
  if (nodes_.empty()) return;
  has_anchor_prior_ = true;
  anchor_pose_ = nodes_.front().pose;
  anchor_covariance_ = covariance;
}

bool SlidingWindow::add(WindowNode node, WindowNode* evicted) {
  nodes_.push_back(std::move(node));
  if (static_cast<int>(nodes_.size()) > std::max(2, options_.window_size)) {
    if (evicted) *evicted = std::move(nodes_.front());
    nodes_.pop_front();
    // The new oldest node is held where the last optimization put it, as certain as it was then.
    anchor_pose_ = nodes_.front().pose;
    anchor_covariance_ = second_covariance_;
    return true;
  }
  return false;
}

Eigen::Matrix3d SlidingWindow::optimize() {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity() * 1e3;
  if (nodes_.empty()) return cov;
  const size_t n = nodes_.size();
  std::vector<std::array<double, 3>> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = {nodes_[i].pose.x, nodes_[i].pose.y, nodes_[i].pose.yaw};

  ceres::Problem problem;
  for (size_t i = 0; i < n; ++i) problem.AddParameterBlock(x[i].data(), 3);
  for (size_t i = 1; i < n; ++i) {
    const Pose2 delta = nodes_[i - 1].odom.between(nodes_[i].odom);
    const double dist = std::hypot(delta.x, delta.y), turn = std::abs(delta.yaw);
    const double st = options_.odometry_translation_sigma + options_.odometry_translation_sigma_per_meter * dist;
    const double sr = options_.odometry_rotation_sigma + options_.odometry_rotation_sigma_per_radian * turn;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OdometryEdge, 3, 3, 3>(new OdometryEdge(delta, st, sr)),
                             nullptr, x[i - 1].data(), x[i].data());
  }
  bool any_match = false;
  for (size_t i = 0; i < n; ++i)
    for (const auto& c : nodes_[i].constraints) {
      if (c.information.isZero()) continue;
      const Pose2 measured = c.submap_pose * c.relative_pose;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<MatchEdge, 3, 3>(new MatchEdge(measured, sqrtInformation(c.information))),
                               new ceres::CauchyLoss(options_.match_loss_scale), x[i].data());
      any_match = true;
    }
  // The oldest node carries what the window knew about it before (prior), or is fixed if nothing is known.
  if (has_anchor_prior_) {
    const Eigen::Matrix3d info = anchor_covariance_.inverse();
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<MatchEdge, 3, 3>(new MatchEdge(anchor_pose_, sqrtInformation(info))),
                             nullptr, x[0].data());
  } else if (n > 1 || !any_match) {
    problem.SetParameterBlockConstant(x[0].data());
  }
  if (n == 1 && !any_match && !has_anchor_prior_) return cov;

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;  // a chain: sparse beats dense beyond a few nodes
  so.max_num_iterations = options_.max_num_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (size_t i = 0; i < n; ++i) nodes_[i].pose = Pose2(x[i][0], x[i][1], normalizeAngle(x[i][2]));

  // Marginal covariances of the newest node (the answer) and of the second-oldest (the next anchor's prior).
  // The anchor prior makes the problem full rank, so the sparse QR (fast on this chain) works; the SVD is
  // the fallback for the rank-deficient start without a prior.
  const double* newest = x[n - 1].data();
  const double* second = x[std::min<size_t>(1, n - 1)].data();
  std::vector<std::pair<const double*, const double*>> blocks{{newest, newest}};
  if (second != newest) blocks.emplace_back(second, second);
  ceres::Covariance::Options co;
  co.algorithm_type = has_anchor_prior_ ? ceres::SPARSE_QR : ceres::DENSE_SVD;
  co.null_space_rank = -1;
  ceres::Covariance covariance(co);
  bool computed = !problem.IsParameterBlockConstant(const_cast<double*>(newest)) && covariance.Compute(blocks, &problem);
  if (!computed && co.algorithm_type == ceres::SPARSE_QR) {
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance dense(co);
    computed = dense.Compute(blocks, &problem);
    if (computed) {
      double c[9];
      dense.GetCovarianceBlock(newest, newest, c);
      cov = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
      dense.GetCovarianceBlock(second, second, c);
      second_covariance_ = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c) + Eigen::Matrix3d::Identity() * 1e-9;
    }
    return cov;
  }
  if (computed) {
    double c[9];
    covariance.GetCovarianceBlock(newest, newest, c);
    cov = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
    if (second != newest) {
      covariance.GetCovarianceBlock(second, second, c);
      second_covariance_ = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
    } else {
      second_covariance_ = cov;
    }
    // Keep priors positive definite (a degenerate direction stays finite but very uncertain).
    second_covariance_ += Eigen::Matrix3d::Identity() * 1e-9;
  }
  return cov;
}

}  // namespace graph_localizer
