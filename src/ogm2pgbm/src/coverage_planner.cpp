#include "ogm2pgbm/coverage_planner.h"

#include <algorithm>
#include <deque>
#include <opencv2/imgproc.hpp>

namespace ogm2pgbm {

namespace {

constexpr int kDx[8] = {1, 0, -1, 0, 1, -1, -1, 1};
constexpr int kDy[8] = {0, 1, 0, -1, 1, 1, -1, -1};

// Breadth-first step distances from `start` over cells with label `label`; returns the farthest cell.
int wavefront(const cv::Mat1i& labels, int label, int start, std::vector<int>* dist) {
  const int w = labels.cols, h = labels.rows;
  std::deque<int> queue{start};
  (*dist)[start] = 0;
  int last = start;
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    last = i;
    const int x = i % w, y = i / w;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
      const int j = ny * w + nx;
      if (labels(ny, nx) == label && (*dist)[j] < 0) {
        (*dist)[j] = (*dist)[i] + 1;
        queue.push_back(j);
      }
    }
  }
  return last;
}

}  // namespace

std::vector<std::vector<cv::Point>> CoveragePlanner::plan(const cv::Mat1b& region) const {
  cv::Mat1i labels;
  cv::Mat stats, centroids;
  const int n = cv::connectedComponentsWithStats(region, labels, stats, centroids, 8, CV_32S);
  const int w = region.cols, h = region.rows;
  std::vector<int> first_cell(n, -1);
  for (int y = 0; y < h && n > 1; ++y)
    for (int x = 0; x < w; ++x) {
      const int l = labels(y, x);
      if (l > 0 && first_cell[l] < 0) first_cell[l] = y * w + x;
    }

  std::vector<int> dist(static_cast<size_t>(w) * h, -1);
  std::vector<int> scratch(static_cast<size_t>(w) * h, -1);
  std::vector<uint8_t> visited(static_cast<size_t>(w) * h, 0);
  std::vector<std::vector<cv::Point>> paths;
  std::vector<int> order;
  for (int l = 1; l < n; ++l) order.push_back(l);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });

  for (int l : order) {
    // Goal: one end of the part (farthest from an arbitrary cell); sweep start: farthest from the goal.
    const int goal = wavefront(labels, l, first_cell[l], &scratch);
    const int start = wavefront(labels, l, goal, &dist);

    std::vector<cv::Point> path;
    std::vector<int> stack{start};
    visited[start] = 1;
    path.emplace_back(start % w, start / w);
    size_t last_new = 0;  // path length after the last newly visited cell
    while (!stack.empty()) {
      const int i = stack.back();
      const int x = i % w, y = i / w;
      int best = -1, best_d = -1;
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kDx[k], ny = y + kDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const int j = ny * w + nx;
        if (labels(ny, nx) == l && !visited[j] && dist[j] > best_d) {
          best = j;
          best_d = dist[j];
        }
      }
      if (best >= 0) {
        visited[best] = 1;
        stack.push_back(best);
        path.emplace_back(best % w, best / w);
        last_new = path.size();
      } else {
        stack.pop_back();
        if (!stack.empty()) path.emplace_back(stack.back() % w, stack.back() / w);
      }
    }
    path.resize(last_new);  // no need to walk back to the start after the last new cell
    paths.push_back(std::move(path));
  }
  return paths;
}

}  // namespace ogm2pgbm
