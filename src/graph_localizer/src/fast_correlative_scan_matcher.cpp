#include "graph_localizer/fast_correlative_scan_matcher.h"

#include <algorithm>
#include <cmath>

namespace graph_localizer {

FastCorrelativeScanMatcher::FastCorrelativeScanMatcher(const MatchingGrid& grid,
                                                       const FastCorrelativeScanMatcherOptions& options)
    : grid_(grid), options_(options) {
  const int depth = std::max(1, options.branch_and_bound_depth);
  pad_ = 1 << (depth - 1);
  width_ = grid.width() + 2 * pad_;
  height_ = grid.height() + 2 * pad_;
  levels_.resize(depth);
  std::vector<float>& base = levels_[0];
  base.assign(static_cast<size_t>(width_) * height_, 0.0f);
  const std::vector<float>& l = grid.likelihood();
  for (int y = 0; y < grid.height(); ++y)
    std::copy(l.begin() + static_cast<size_t>(y) * grid.width(), l.begin() + static_cast<size_t>(y + 1) * grid.width(),
              base.begin() + static_cast<size_t>(y + pad_) * width_ + pad_);
  // Level k from level k-1: the max of four windows of half the width.
  for (int k = 1; k < depth; ++k) {
    const int h = 1 << (k - 1);
    const std::vector<float>& prev = levels_[k - 1];
    std::vector<float>& cur = levels_[k];
    cur.assign(prev.size(), 0.0f);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const int x2 = std::min(x + h, width_ - 1), y2 = std::min(y + h, height_ - 1);
        cur[static_cast<size_t>(y) * width_ + x] =
            std::max(std::max(prev[static_cast<size_t>(y) * width_ + x], prev[static_cast<size_t>(y) * width_ + x2]),
                     std::max(prev[static_cast<size_t>(y2) * width_ + x], prev[static_cast<size_t>(y2) * width_ + x2]));
      }
  }
}

double FastCorrelativeScanMatcher::scoreCandidate(int level, const std::vector<Eigen::Vector2i>& cells, int x,
                                                  int y) const {
  const std::vector<float>& g = levels_[level];
  double sum = 0.0;
  for (const auto& c : cells) {
    const int cx = c.x() + x, cy = c.y() + y;
    if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) continue;
    sum += g[static_cast<size_t>(cy) * width_ + cx];
  }
  return cells.empty() ? 0.0 : sum / cells.size();
}

double FastCorrelativeScanMatcher::score(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const {
  if (points.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& p : points) sum += grid_.likelihoodAt(pose * p);
  return sum / points.size();
}

CorrelativeMatch FastCorrelativeScanMatcher::matchLocal(const Pose2& center, const std::vector<Eigen::Vector2d>& points) const {
  return match(center, options_.linear_search_window, options_.angular_search_window, points, options_.min_score);
}

CorrelativeMatch FastCorrelativeScanMatcher::matchGlobal(const std::vector<Eigen::Vector2d>& points) const {
  // Centre of the grid, window covering all of it, all headings.
  const Eigen::Vector2d half(0.5 * grid_.width() * grid_.resolution(), 0.5 * grid_.height() * grid_.resolution());
  const Eigen::Vector2d c = grid_.gridToWorld() * (grid_.origin() + half);
  return match(Pose2(c.x(), c.y(), grid_.gridToWorld().yaw), half.maxCoeff() + grid_.resolution(), M_PI, points,
               options_.global_localization_min_score);
}

CorrelativeMatch FastCorrelativeScanMatcher::match(const Pose2& center, double linear_window, double angular_window,
                                                   const std::vector<Eigen::Vector2d>& points, double min_score) const {
  CorrelativeMatch best;
  if (points.empty()) return best;
  const double res = grid_.resolution();
  double max_range = 0.0;
  for (const auto& p : points) max_range = std::max(max_range, p.norm());
  // Angular step: the farthest point moves by at most one cell between neighbouring headings.
  const double step = max_range > res ? std::acos(1.0 - res * res / (2.0 * max_range * max_range)) : 0.1;
  const int num_angles = std::max(1, static_cast<int>(std::ceil(angular_window / step)));
  const int full_circle = angular_window >= M_PI - 1e-9;
  const int count = full_circle ? static_cast<int>(std::ceil(2.0 * M_PI / step)) : 2 * num_angles + 1;

  // Points rotated for each heading, in level-0 cells relative to the window's centre cell.
  const Pose2 to_grid = grid_.worldToGrid();
  const Eigen::Vector2d c_grid = to_grid * center.translation() - grid_.origin();
  const int cx = static_cast<int>(std::floor(c_grid.x() / res)) + pad_;
  const int cy = static_cast<int>(std::floor(c_grid.y() / res)) + pad_;
  const Eigen::Vector2d c_off((cx - pad_ + 0.5) * res - c_grid.x(), (cy - pad_ + 0.5) * res - c_grid.y());
  std::vector<double> angles(count);
  std::vector<std::vector<Eigen::Vector2i>> rotated(count);
  for (int a = 0; a < count; ++a) {
    angles[a] = full_circle ? -M_PI + a * (2.0 * M_PI / count) : (a - num_angles) * step;
    const double yaw = center.yaw + angles[a] + to_grid.yaw;  // heading in the grid frame
    const double ca = std::cos(yaw), sa = std::sin(yaw);
    rotated[a].reserve(points.size());
    for (const auto& p : points) {
      // Point in the grid relative to the window centre cell's centre.
      const double gx = ca * p.x() - sa * p.y() - c_off.x();
      const double gy = sa * p.x() + ca * p.y() - c_off.y();
      rotated[a].emplace_back(static_cast<int>(std::floor(gx / res + 0.5)) + cx,
                              static_cast<int>(std::floor(gy / res + 0.5)) + cy);
    }
  }

  // Top-level candidates tile the linear window.
  const int depth = static_cast<int>(levels_.size());
  const int top = depth - 1;
  const int top_step = 1 << top;
  const int half_cells = static_cast<int>(std::ceil(linear_window / res));
  std::vector<Candidate> candidates;
  for (int a = 0; a < count; ++a)
    for (int y = -half_cells; y <= half_cells; y += top_step)
      for (int x = -half_cells; x <= half_cells; x += top_step)
        candidates.push_back({a, x, y, scoreCandidate(top, rotated[a], x, y)});
  double best_score = min_score;
  const Candidate* best_candidate = nullptr;
  std::vector<Candidate> storage;
  Candidate result{};
  search(top, candidates, rotated, &best, &best_candidate, &best_score, &storage);
  if (best.found) {
    // `best.pose` holds the level-0 cell offset and heading index found by search().
    const int a = static_cast<int>(best.pose.yaw);
    const Eigen::Vector2d offset_grid((best.pose.x) * res, (best.pose.y) * res);
    const Eigen::Vector2d t_grid = c_grid + offset_grid;  // the window centre moved by whole cells
    const Pose2 g2w = grid_.gridToWorld();
    const Eigen::Vector2d t_world = g2w * (t_grid + grid_.origin());
    best.pose = Pose2(t_world.x(), t_world.y(), normalizeAngle(center.yaw + angles[a]));
  }
  (void)result;
  return best;
}

void FastCorrelativeScanMatcher::search(int level, std::vector<Candidate>& candidates,
                                        const std::vector<std::vector<Eigen::Vector2i>>& rotated,
                                        CorrelativeMatch* best, const Candidate** best_candidate, double* best_score,
                                        std::vector<Candidate>* storage) const {
  // Highest upper bound first; ties broken by position so the search is deterministic.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.angle_index != b.angle_index) return a.angle_index < b.angle_index;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  });
  for (const Candidate& c : candidates) {
    if (c.score <= *best_score) break;  // bounds only decrease from here
    if (level == 0) {
      *best_score = c.score;
      best->found = true;
      best->score = c.score;
      best->pose = Pose2(c.x, c.y, c.angle_index);  // decoded by match()
      continue;
    }
    const int h = 1 << (level - 1);
    std::vector<Candidate> children;
    children.reserve(4);
    for (int dy : {0, h})
      for (int dx : {0, h})
        children.push_back({c.angle_index, c.x + dx, c.y + dy, scoreCandidate(level - 1, rotated[c.angle_index], c.x + dx, c.y + dy)});
    search(level - 1, children, rotated, best, best_candidate, best_score, storage);
  }
}

}  // namespace graph_localizer
