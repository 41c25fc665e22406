#include "graph_localizer/sliding_window.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace graph_localizer {

namespace {

// One residual of the window: a unary factor on node b (a match constraint, the anchor prior: b's pose equals z)
// or a relative one between nodes a < b (odometry, a scan-to-scan edge: b in a's frame equals z), whitened by
// the square root of its information, with a Cauchy loss of scale loss_scale (in stds; 0 = none).
struct Factor {
  int a = -1, b = 0;
  Pose2 z;
  Eigen::Matrix3d sqrt_information = Eigen::Matrix3d::Identity();
  double loss_scale = 0.0;
};

// Whitened residual of a factor at the poses x and its Jacobians with respect to nodes a and b.
Eigen::Vector3d linearize(const Factor& f, const std::vector<Eigen::Vector3d>& x, Eigen::Matrix3d* ja,
                          Eigen::Matrix3d* jb) {
  const Eigen::Vector3d& xb = x[f.b];
  Eigen::Vector3d e;
  if (f.a < 0) {
    e << xb.x() - f.z.x, xb.y() - f.z.y, normalizeAngle(xb.z() - f.z.yaw);
    if (jb) *jb = f.sqrt_information;
    return f.sqrt_information * e;
  }
  const Eigen::Vector3d& xa = x[f.a];
  const double c = std::cos(xa.z()), s = std::sin(xa.z());
  const double dx = xb.x() - xa.x(), dy = xb.y() - xa.y();
  e << c * dx + s * dy - f.z.x, -s * dx + c * dy - f.z.y, normalizeAngle(xb.z() - xa.z() - f.z.yaw);
  if (ja) {
    Eigen::Matrix3d d;
    d << -c, -s, -s * dx + c * dy, s, -c, -c * dx - s * dy, 0.0, 0.0, -1.0;
    *ja = f.sqrt_information * d;
  }
  if (jb) {
    Eigen::Matrix3d d;
    d << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
    *jb = f.sqrt_information * d;
  }
  return f.sqrt_information * e;
}

// Cauchy's loss rho(s) = a^2 log(1 + s / a^2) of a squared whitened residual s, and its slope (the weight of the
// factor in the normal equations: iteratively reweighted least squares).
double robustCost(const Factor& f, double s, double* weight) {
  if (f.loss_scale <= 0.0) {
    if (weight) *weight = 1.0;
    return s;
  }
  const double b = f.loss_scale * f.loss_scale;
  if (weight) *weight = 1.0 / (1.0 + s / b);
  return b * std::log1p(s / b);
}

// In-place Cholesky factorization of a symmetric positive definite matrix whose non-zeros lie within `band` of
// the diagonal (lower triangle used and overwritten with L). The window is a chain with scan-to-scan edges a few
// nodes back: O(n band^2).
bool bandCholesky(Eigen::MatrixXd* m, int band) {
  Eigen::MatrixXd& a = *m;
  const int n = static_cast<int>(a.rows());
  for (int j = 0; j < n; ++j) {
    const int lo = std::max(0, j - band);
    double d = a(j, j);
    for (int k = lo; k < j; ++k) d -= a(j, k) * a(j, k);
    if (!(d > 0.0)) return false;
    const double l = std::sqrt(d);
    a(j, j) = l;
    for (int i = j + 1; i <= std::min(n - 1, j + band); ++i) {
      double v = a(i, j);
      for (int k = std::max(lo, i - band); k < j; ++k) v -= a(i, k) * a(j, k);
      a(i, j) = v / l;
    }
  }
  return true;
}

// Solves L L^T x = b in place for the band factor of bandCholesky.
void bandSolve(const Eigen::MatrixXd& l, int band, Eigen::Ref<Eigen::MatrixXd> b) {
  const int n = static_cast<int>(l.rows());
  for (int c = 0; c < b.cols(); ++c) {
    for (int i = 0; i < n; ++i) {
      double v = b(i, c);
      for (int k = std::max(0, i - band); k < i; ++k) v -= l(i, k) * b(k, c);
      b(i, c) = v / l(i, i);
    }
    for (int i = n - 1; i >= 0; --i) {
      double v = b(i, c);
      for (int k = i + 1; k <= std::min(n - 1, i + band); ++k) v -= l(k, i) * b(k, c);
      b(i, c) = v / l(i, i);
    }
  }
}

// The window's least-squares problem: cost 0.5 sum rho(|r|^2), Gauss-Newton normal equations with the factors'
// robust weights, node `fixed` (or -1) held constant (no columns).
class WindowProblem {
 public:
  WindowProblem(std::vector<Factor> factors, int nodes, int fixed) : factors_(std::move(factors)), n_(nodes), fixed_(fixed) {
    for (const Factor& f : factors_)
      if (f.a >= 0) band_ = std::max(band_, 3 * (f.b - f.a) + 2);
  }
  int band() const { return band_; }
  double cost(const std::vector<Eigen::Vector3d>& x) const {
    double c = 0.0;
    for (const Factor& f : factors_) c += robustCost(f, linearize(f, x, nullptr, nullptr).squaredNorm(), nullptr);
    return 0.5 * c;
  }
  // Lower band of J^T W J into h (3n x 3n, zeroed here), J^T W r into g; returns the cost.
  double linearizeAll(const std::vector<Eigen::Vector3d>& x, Eigen::MatrixXd* h, Eigen::VectorXd* g) const {
    h->setZero(3 * n_, 3 * n_);
    g->setZero(3 * n_);
    double c = 0.0;
    Eigen::Matrix3d ja, jb;
    for (const Factor& f : factors_) {
      const Eigen::Vector3d r = linearize(f, x, &ja, &jb);
      double w = 1.0;
      c += robustCost(f, r.squaredNorm(), &w);
      const bool use_b = f.b != fixed_, use_a = f.a >= 0 && f.a != fixed_;
      const int ib = 3 * f.b, ia = 3 * f.a;
      if (use_b) {
        h->block<3, 3>(ib, ib) += w * jb.transpose() * jb;
        g->segment<3>(ib) += w * jb.transpose() * r;
      }
      if (use_a) {
        h->block<3, 3>(ia, ia) += w * ja.transpose() * ja;
        g->segment<3>(ia) += w * ja.transpose() * r;
      }
      if (use_a && use_b) h->block<3, 3>(ib, ia) += w * jb.transpose() * ja;  // lower triangle: b > a
    }
    return 0.5 * c;
  }

 private:
  std::vector<Factor> factors_;
  int n_ = 0, fixed_ = -1, band_ = 2;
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
  const int n = static_cast<int>(nodes_.size());
  std::vector<Eigen::Vector3d> x(n);
  for (int i = 0; i < n; ++i) x[i] = Eigen::Vector3d(nodes_[i].pose.x, nodes_[i].pose.y, nodes_[i].pose.yaw);

  std::vector<Factor> factors;
  for (int i = 1; i < n; ++i) {
    Factor f;
    f.a = i - 1;
    f.b = i;
    f.z = nodes_[i - 1].odom.between(nodes_[i].odom);
    f.sqrt_information = odometryCovariance(f.z).diagonal().cwiseSqrt().cwiseInverse().asDiagonal();
    factors.push_back(f);
  }
  for (int i = 0; i < n; ++i)
    for (const auto& r : nodes_[i].relative) {
      if (r.back < 1 || r.back > i || r.information.isZero()) continue;
      Factor f;
      f.a = i - r.back;
      f.b = i;
      f.z = r.relative;
      f.sqrt_information = sqrtInformation(r.information);
      f.loss_scale = options_.scan_to_scan_loss_scale;
      factors.push_back(f);
    }
  bool any_match = false;
  for (int i = 0; i < n; ++i)
    for (const auto& c : nodes_[i].constraints) {
      if (c.information.isZero()) continue;
      Factor f;
      f.b = i;
      f.z = c.submap_pose * c.relative_pose;
      f.sqrt_information = sqrtInformation(c.information);
      f.loss_scale = options_.match_loss_scale;
      factors.push_back(f);
      any_match = true;
    }
  // The oldest node carries what the window knew about it before (prior), or is fixed if nothing is known.
  int fixed = -1;
  if (has_anchor_prior_) {
    Factor f;
    f.b = 0;
    f.z = anchor_pose_;
    f.sqrt_information = sqrtInformation(anchor_covariance_.inverse());
    factors.push_back(f);
  } else if (n > 1 || !any_match) {
    fixed = 0;
  }
  if (n == 1 && fixed == 0) return cov;

  // Levenberg-Marquardt on the banded normal equations (a chain, with scan-to-scan edges a few nodes back):
  // O(window x band^2) per iteration, single-threaded and deterministic. The damping mu scales H's diagonal; a
  // step is taken when it lowers the cost by at least 0.1 % of what the linear model promised; the solve stops
  // when a step lowers the cost by less than function_tolerance of it, or after max_num_iterations steps.
  const WindowProblem problem(std::move(factors), n, fixed);
  const int dim = 3 * n, band = problem.band();
  Eigen::MatrixXd h, a;
  Eigen::VectorXd g, step;
  double cost = problem.linearizeAll(x, &h, &g);
  double mu = 1e-4, nu = 2.0;
  std::vector<Eigen::Vector3d> trial(n);
  for (int iteration = 0; iteration < options_.max_num_iterations; ++iteration) {
    a = h;
    for (int k = 0; k < dim; ++k) {
      const bool is_fixed = k / 3 == fixed;
      a(k, k) = is_fixed ? 1.0 : h(k, k) + mu * std::clamp(h(k, k), 1e-6, 1e32);
    }
    step = -g;
    if (!bandCholesky(&a, band)) {
      mu *= nu, nu *= 2.0;
      continue;
    }
    bandSolve(a, band, step);
    // The model's decrease -(g' dx + dx' H dx / 2), H from its lower band.
    double quadratic = 0.0;
    for (int j = 0; j < dim; ++j) {
      quadratic += h(j, j) * step[j] * step[j];
      for (int i = j + 1; i <= std::min(dim - 1, j + band); ++i) quadratic += 2.0 * h(i, j) * step[i] * step[j];
    }
    const double predicted = -(g.dot(step) + 0.5 * quadratic);
    for (int i = 0; i < n; ++i) trial[i] = x[i] + step.segment<3>(3 * i);
    const double trial_cost = problem.cost(trial);
    const double decrease = cost - trial_cost;
    if (!(predicted > 0.0) || !(decrease > 1e-3 * predicted)) {
      if (!(predicted > 0.0) && step.lpNorm<Eigen::Infinity>() < 1e-12) break;  // at the optimum already
      mu *= nu, nu *= 2.0;
      continue;
    }
    x.swap(trial);
    const double rho = decrease / predicted;
    mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
    mu = std::max(mu, 1e-16);
    nu = 2.0;
    const bool converged = decrease <= options_.function_tolerance * cost;
    cost = problem.linearizeAll(x, &h, &g);
    if (converged) break;
  }
  for (int i = 0; i < n; ++i) nodes_[i].pose = Pose2(x[i].x(), x[i].y(), normalizeAngle(x[i].z()));

  // Marginal covariance of the newest node (the answer): its block of the inverse Gauss-Newton Hessian J^T W J at
  // the optimum (robust weights applied), from the band factor and three right-hand sides. A fixed node has no
  // columns: a tiny ridge keeps the matrix invertible. (Only the oldest node is ever fixed, and a window of one
  // fixed node returned above: the newest is always free here.)
  a = h;
  for (int k = 0; k < dim; ++k) a(k, k) += 1e-12;
  if (!bandCholesky(&a, band)) return cov;
  Eigen::MatrixXd columns = Eigen::MatrixXd::Zero(dim, 3);
  for (int k = 0; k < 3; ++k) columns(dim - 3 + k, k) = 1.0;
  bandSolve(a, band, columns);
  cov = columns.bottomRows<3>();
  return 0.5 * (cov + cov.transpose());
}

}  // namespace graph_localizer
