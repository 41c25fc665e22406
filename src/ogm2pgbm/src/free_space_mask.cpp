#include "ogm2pgbm/free_space_mask.h"

#include <cmath>
#include <queue>
#include <opencv2/imgproc.hpp>

namespace ogm2pgbm {

namespace {

// Marks (255) the cells of `passable` 4-connected to the image border.
cv::Mat1b floodFromBorder(const cv::Mat1b& passable) {
  cv::Mat1b reached(passable.size(), uchar(0));
  std::vector<cv::Point> stack;
  auto seed = [&](int x, int y) {
    if (passable(y, x) && !reached(y, x)) {
      reached(y, x) = 255;
      stack.emplace_back(x, y);
    }
  };
  const int w = passable.cols, h = passable.rows;
  for (int x = 0; x < w; ++x) {
    seed(x, 0);
    seed(x, h - 1);
  }
  for (int y = 0; y < h; ++y) {
    seed(0, y);
    seed(w - 1, y);
  }
  while (!stack.empty()) {
    const cv::Point p = stack.back();
    stack.pop_back();
    if (p.x > 0) seed(p.x - 1, p.y);
    if (p.x < w - 1) seed(p.x + 1, p.y);
    if (p.y > 0) seed(p.x, p.y - 1);
    if (p.y < h - 1) seed(p.x, p.y + 1);
  }
  return reached;
}


// The outside of a map that is white outside, without leaking into the building through openings
// narrower than 2 r: seeds are border-connected free cells farther than r from anything not free; the
// outside is then every free cell covered by an obstacle-free disc around a seed (the union of the seeds'
// largest free discs, grown geodesically through free cells). Such a disc cannot pass an opening narrower
// than its diameter, so rooms behind doors stay inside.
cv::Mat1b outsideBehindOpenings(const cv::Mat1b& free, double r) {
  cv::Mat1f clearance;  // distance [cells] to the nearest cell that is not free
  cv::distanceTransform(free, clearance, cv::DIST_L2, cv::DIST_MASK_5);
  cv::Mat1b wide = free.clone();
  wide.setTo(0, clearance <= r);
  cv::Mat1b seeds = floodFromBorder(wide);
  if (cv::countNonZero(seeds) == 0) return floodFromBorder(free);  // no wide outside: plain flood

  // Max-heap propagation of the remaining disc radius: reach(p) = max over seeds q of D(q) - dist(p, q).
  const int w = free.cols, h = free.rows;
  cv::Mat1f reach(h, w, -1.0f);
  using Item = std::pair<float, int>;
  std::priority_queue<Item> queue;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (seeds(y, x)) {
        reach(y, x) = clearance(y, x);
        queue.emplace(clearance(y, x), y * w + x);
      }
  constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  const float kStep[8] = {1.0f, 1.0f, 1.0f, 1.0f, 1.41421356f, 1.41421356f, 1.41421356f, 1.41421356f};
  while (!queue.empty()) {
    const auto [value, i] = queue.top();
    queue.pop();
    const int x = i % w, y = i / w;
    if (value < reach(y, x)) continue;  // stale entry
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= w || ny >= h || !free(ny, nx)) continue;
      const float v = value - kStep[k];
      if (v >= 0.0f && v > reach(ny, nx)) {
        reach(ny, nx) = v;
        queue.emplace(v, ny * w + nx);
      }
    }
  }
  cv::Mat1b outside = (reach >= 0.0f);
  return outside & free;
}

}  // namespace

FreeSpace FreeSpaceMask::compute(const bim_map_server::OccupancyMap& map) const {
  FreeSpace out;
  const int w = map.width, h = map.height;
  cv::Mat1b free(h, w, uchar(0));
  out.occupied = cv::Mat1b(h, w, uchar(0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int v = map.at(x, y);
      if (v >= 0 && v <= options_.free_max) free(y, x) = 255;
      else if (v >= options_.occupied_min) out.occupied(y, x) = 255;
    }
  out.free_cells = static_cast<size_t>(cv::countNonZero(free));

  cv::Mat1b outside = floodFromBorder(free);
  out.touched_border = cv::countNonZero(outside) > 0;
  if (out.touched_border) {
    outside = outsideBehindOpenings(free, options_.max_gap / 2.0 / map.resolution);
    out.warning = "free space touches the map border (the map is white outside); treating the free space "
                  "connected to the border as outside, with openings up to " +
                  std::to_string(options_.max_gap).substr(0, 4) + " m taken as doors into the building";
  }
  cv::Mat1b inside = free & ~outside;

  // Drop specks, and (for maps white outside) nooks of the outer wall that the outside discs could not
  // reach into: small parts that touch the outside. Count the remaining components.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(inside, labels, stats, centroids, 8, CV_32S);
  const double cell_area = map.resolution * map.resolution;
  const int min_cells = static_cast<int>(std::ceil(options_.min_component_area / cell_area));
  const int min_cells_at_outside = static_cast<int>(std::ceil(2.0 * options_.max_gap * options_.max_gap / cell_area));
  std::vector<char> touches_outside(n, 0);
  if (out.touched_border) {
    cv::Mat1b near_outside;
    cv::dilate(outside, near_outside, cv::Mat());
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (near_outside(y, x)) touches_outside[labels.at<int>(y, x)] = 1;
  }
  std::vector<uchar> keep(n, 0);
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area >= min_cells && !(touches_outside[i] && area < min_cells_at_outside)) {
      keep[i] = 255;
      ++out.num_components;
    }
  }
  out.inside = cv::Mat1b(h, w, uchar(0));
  for (int y = 0; y < h; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* o = out.inside.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) o[x] = keep[l[x]];
  }
  out.inside_cells = static_cast<size_t>(cv::countNonZero(out.inside));
  out.outside_free_cells = out.free_cells - static_cast<size_t>(cv::countNonZero(free & ~outside));
  return out;
}

}  // namespace ogm2pgbm
