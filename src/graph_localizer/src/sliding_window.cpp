#include "graph_localizer/sliding_window.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>

namespace graph_localizer {

namespace {

template <typename T>
T wrap(const T& a) {
  return ceres::atan2(ceres::sin(a), ceres::cos(a));
}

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

// Node b in node a's frame equals a relative measurement (odometry, a scan-to-scan match), whitened by the
// square root of its information.
class RelativeEdge {
 public:
  RelativeEdge(const Pose2& relative, const Eigen::Matrix3d& sqrt_information) : z_(relative), l_(sqrt_information) {}
  template <typename T>
  bool operator()(const T* const a, const T* const b, T* r) const {
    const T c = ceres::cos(a[2]), s = ceres::sin(a[2]);
    const T dx = b[0] - a[0], dy = b[1] - a[1];
    const T e[3] = {c * dx + s * dy - z_.x, -s * dx + c * dy - z_.y, wrap(T(b[2] - a[2] - z_.yaw))};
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

// Dx1/dx0 and dx1/ddelta of x1 = x0 (+) delta.
void composeJacobians(const Pose2& x0, const Pose2& delta, Eigen::Matrix3d* jx, Eigen::Matrix3d* jd) {
  const double c = std::cos(x0.yaw), s = std::sin(x0.yaw);
  *jx << 1.0, 0.0, -s * delta.x - c * delta.y, 0.0, 1.0, c * delta.x - s * delta.y, 0.0, 0.0, 1.0;
  *jd << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
}

}  // namespace

Eigen::Matrix3d SlidingWindow::odometryCovariance(const Pose2& delta) const {
  const double dist = std::hypot(delta.x, delta.y), turn = std::abs(delta.yaw);
  const double st = options_.odometry_translation_sigma + options_.odometry_translation_sigma_per_meter * dist;
  const double sr = options_.odometry_rotation_sigma + options_.odometry_rotation_sigma_per_radian * turn;
  return Eigen::Vector3d(st * st, st * st, sr * sr).asDiagonal();
}

void SlidingWindow::marginalizeOldest() {
  // What the window knew about the oldest node alone (its prior and its own match constraints, robustly
  // weighted as at the last optimum), carried to the next node through the odometry edge between them: the
  // Schur complement of the chain, linearized at the estimate. Constraints of the nodes that stay are not in
  // it (the old anchor of the second node's marginal covariance counted them twice).
  const WindowNode& a = nodes_[0];
  const WindowNode& b = nodes_[1];
  Eigen::Matrix3d info = has_anchor_prior_ ? Eigen::Matrix3d(anchor_covariance_.inverse()) : Eigen::Matrix3d::Zero();
  for (const auto& c : a.constraints) {
    if (c.information.isZero()) continue;
    const Pose2 z = c.submap_pose * c.relative_pose;
    const Eigen::Vector3d e(a.pose.x - z.x, a.pose.y - z.y, normalizeAngle(a.pose.yaw - z.yaw));
    const double s2 = e.dot(c.information * e) / (options_.match_loss_scale * options_.match_loss_scale);
    info += c.information / (1.0 + s2);  // Cauchy's weight at the residual
  }
  const Eigen::Matrix3d ridge = Eigen::Vector3d(1e-6, 1e-6, 1e-8).asDiagonal();  // nothing known: very vague
  const Eigen::Matrix3d cov_a = (info + ridge).inverse();
  const Pose2 delta = a.odom.between(b.odom);
  Eigen::Matrix3d jx, jd;
  composeJacobians(a.pose, delta, &jx, &jd);
  anchor_covariance_ = jx * cov_a * jx.transpose() + jd * odometryCovariance(delta) * jd.transpose();
  anchor_pose_ = b.pose;
  has_anchor_prior_ = true;
}

void SlidingWindow::setAnchorCovariance(const Eigen::Matrix3d& covariance) {
  if (nodes_.empty()) return;
  has_anchor_prior_ = true;
  anchor_pose_ = nodes_.front().pose;
  anchor_covariance_ = covariance;
}

bool SlidingWindow::add(WindowNode node, WindowNode* evicted) {
  nodes_.push_back(std::move(node));
  if (static_cast<int>(nodes_.size()) > std::max(2, options_.window_size)) {
    marginalizeOldest();
    if (evicted) *evicted = std::move(nodes_.front());
    nodes_.pop_front();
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
    const Eigen::Matrix3d odometry_sqrt_information = odometryCovariance(delta).diagonal().cwiseSqrt().cwiseInverse().asDiagonal();
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RelativeEdge, 3, 3, 3>(new RelativeEdge(delta, odometry_sqrt_information)),
                             nullptr, x[i - 1].data(), x[i].data());
  }
  for (size_t i = 0; i < n; ++i)
    for (const auto& r : nodes_[i].relative) {
      if (r.back < 1 || static_cast<size_t>(r.back) > i || r.information.isZero()) continue;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RelativeEdge, 3, 3, 3>(
                                   new RelativeEdge(r.relative, sqrtInformation(r.information))),
                               new ceres::CauchyLoss(options_.scan_to_scan_loss_scale), x[i - r.back].data(), x[i].data());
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
  // The window is a chain (odometry edges between neighbours): its normal equations are banded, so a sparse
  // Cholesky costs O(window) where the dense one cost O(window^3) (60 nodes: 4.3 -> ~1.5 ms per scan). Eigen's
  // simplicial factorization is single-threaded and deterministic; dense where Ceres was built without it.
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else {
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  }
  so.max_num_iterations = options_.max_num_iterations;
  so.function_tolerance = options_.function_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (size_t i = 0; i < n; ++i) nodes_[i].pose = Pose2(x[i][0], x[i][1], normalizeAngle(x[i][2]));

  // Marginal covariance of the newest node (the answer): a block of the inverse Gauss-Newton Hessian J^T J at
  // the optimum (robust losses applied). J^T J is banded like the solve's normal equations: a sparse LDLT and
  // three right-hand sides give the block in O(window), deterministic like the solve.
  ceres::CRSMatrix jac;
  ceres::Problem::EvaluateOptions eo;
  for (size_t i = 0; i < n; ++i) eo.parameter_blocks.push_back(x[i].data());
  if (!problem.Evaluate(eo, nullptr, nullptr, nullptr, &jac)) return cov;
  const int cols = jac.num_cols;
  std::vector<Eigen::Triplet<double>> entries;
  for (int r = 0; r < jac.num_rows; ++r)
    for (int a = jac.rows[r]; a < jac.rows[r + 1]; ++a)
      for (int b = jac.rows[r]; b < jac.rows[r + 1]; ++b)
        entries.emplace_back(jac.cols[a], jac.cols[b], jac.values[a] * jac.values[b]);
  // A constant block has no columns' information: give it a tiny ridge so the matrix stays invertible.
  for (int c = 0; c < cols; ++c) entries.emplace_back(c, c, 1e-12);
  Eigen::SparseMatrix<double> h(cols, cols);
  h.setFromTriplets(entries.begin(), entries.end());  // duplicates are summed
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(h);
  if (ldlt.info() != Eigen::Success) return cov;
  const int newest = 3 * static_cast<int>(n - 1);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(cols, 3);
  for (int k = 0; k < 3; ++k) rhs(newest + k, k) = 1.0;
  const Eigen::MatrixXd columns = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success) return cov;
  if (!problem.IsParameterBlockConstant(x[n - 1].data())) cov = columns.block<3, 3>(newest, 0);
  return cov;
}

}  // namespace graph_localizer
