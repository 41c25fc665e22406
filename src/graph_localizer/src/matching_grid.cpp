#include "graph_localizer/matching_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace graph_localizer {

MatchingGrid::MatchingGrid(int width, int height, double resolution, const Eigen::Vector2d& origin,
                           const std::vector<int8_t>& occupancy, const Pose2& grid_to_world,
                           const MatchingGridOptions& options)
    : width_(width), height_(height), resolution_(resolution), origin_(origin), grid_to_world_(grid_to_world),
      world_to_grid_(grid_to_world.inverse()) {
  // Between cell centres: free cells' distance to the nearest cell that is not known free, and the other
  // cells' distance to the nearest free cell; the boundary lies half a cell from either centre. Separately,
  // every cell's distance to the nearest wall cell.
  cv::Mat1b free(height, width), not_free(height, width), not_wall(height, width);
  size_t free_cells = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int8_t v = occupancy[static_cast<size_t>(y) * width + x];
      const bool w = v >= 50, f = v >= 0 && v < 50;
      free(y, x) = f ? 255 : 0;
      not_free(y, x) = f ? 0 : 255;
      not_wall(y, x) = w ? 0 : 255;
      occupied_cells_ += w;
      free_cells += f;
    }
  const size_t n_cells = static_cast<size_t>(width) * height;
  // Distance [cells of `from`] to its nearest zero cell; "far" when it has none.
  auto distances = [](const cv::Mat1b& from, bool any_zero) {
    cv::Mat1f d;
    if (any_zero) cv::distanceTransform(from, d, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    else d = cv::Mat1f(from.rows, from.cols, static_cast<float>(from.rows + from.cols));
    return d;
  };
  const cv::Mat1f to_boundary = distances(free, free_cells < n_cells);  // from free cells to not-free
  const cv::Mat1f to_free = distances(not_free, free_cells > 0);        // from not-free cells to free
  const cv::Mat1f to_wall = distances(not_wall, occupied_cells_ > 0);

  const double t = options.truncation;
  const double inv2s2 = 1.0 / (2.0 * options.likelihood_sigma * options.likelihood_sigma);
  wall_distance_.resize(n_cells);
  beyond_depth_.resize(n_cells);
  likelihood_.resize(n_cells);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t i = static_cast<size_t>(y) * width + x;
      const double d = free(y, x) ? (to_boundary(y, x) - 0.5) * resolution : -(to_free(y, x) - 0.5) * resolution;
      beyond_depth_[i] = static_cast<float>(std::max(0.0, -d));
      const double dw = not_wall(y, x) ? std::max(0.0, (to_wall(y, x) - 0.5) * resolution) : 0.0;
      wall_distance_[i] = static_cast<float>(dw);
      likelihood_[i] = static_cast<float>(std::exp(-dw * dw * inv2s2));
    }
  // Wall directions: the distance field's gradient is a wall's normal next to it; the structure tensor,
  // smoothed over a few cells, gives its orientation (sign-free) and how coherent it is.
  if (options.wall_directions) {
    cv::Mat1f d(height, width);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        d(y, x) = free(y, x) ? to_boundary(y, x) : -to_free(y, x);
    cv::Mat1f gx, gy;
    cv::Sobel(d, gx, CV_32F, 1, 0, 3);
    cv::Sobel(d, gy, CV_32F, 0, 1, 3);
    cv::Mat1f jxx = gx.mul(gx), jyy = gy.mul(gy), jxy = gx.mul(gy);
    const cv::Size k(0, 0);
    cv::GaussianBlur(jxx, jxx, k, 1.5);
    cv::GaussianBlur(jyy, jyy, k, 1.5);
    cv::GaussianBlur(jxy, jxy, k, 1.5);
    wall_direction_.resize(n_cells);
    wall_coherence_.resize(n_cells);
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const size_t i = static_cast<size_t>(y) * width + x;
        const double a = jxx(y, x), b = jyy(y, x), c = jxy(y, x);
        const double normal = 0.5 * std::atan2(2.0 * c, a - b);
        wall_direction_[i] = static_cast<float>(normalizeLineAngle(normal + M_PI / 2));
        wall_coherence_[i] = static_cast<float>(a + b > 1e-9 ? std::sqrt((a - b) * (a - b) + 4.0 * c * c) / (a + b) : 0.0);
      }
  }
  // The signed distance for Ceres, on the finer lattice (the masks upsampled cell by cell).
  const double target = options.distance_resolution;
  const int k = target > 0.0 && resolution > target ? static_cast<int>(std::ceil(resolution / target - 1e-6)) : 1;
  sd_resolution_ = resolution / k;
  sd_width_ = width * k;
  sd_height_ = height * k;
  cv::Mat1b fine_free = free, fine_not_free = not_free;
  cv::Mat1f fine_to_boundary = to_boundary, fine_to_free = to_free;
  if (k > 1) {
    cv::resize(free, fine_free, cv::Size(sd_width_, sd_height_), 0, 0, cv::INTER_NEAREST);
    cv::resize(not_free, fine_not_free, cv::Size(sd_width_, sd_height_), 0, 0, cv::INTER_NEAREST);
    fine_to_boundary = distances(fine_free, free_cells < n_cells);
    fine_to_free = distances(fine_not_free, free_cells > 0);
  }
  distance_.resize(static_cast<size_t>(sd_width_) * sd_height_);
  for (int y = 0; y < sd_height_; ++y)
    for (int x = 0; x < sd_width_; ++x) {
      const double d = fine_free(y, x) ? (fine_to_boundary(y, x) - 0.5) * sd_resolution_
                                       : -(fine_to_free(y, x) - 0.5) * sd_resolution_;
      const bool flat = options.plateau_factor > 0.0 && std::abs(d) > options.plateau_factor * t;
      distance_[static_cast<size_t>(y) * sd_width_ + x] = flat ? std::copysign(t, d) : t * std::tanh(d / t);
    }

  world_min_ = Eigen::Vector2d::Constant(1e300);
  world_max_ = Eigen::Vector2d::Constant(-1e300);
  for (const auto& c : {origin, Eigen::Vector2d(origin.x() + width * resolution, origin.y()),
                        Eigen::Vector2d(origin.x(), origin.y() + height * resolution),
                        Eigen::Vector2d(origin.x() + width * resolution, origin.y() + height * resolution)}) {
    const Eigen::Vector2d w = grid_to_world * c;
    world_min_ = world_min_.cwiseMin(w);
    world_max_ = world_max_.cwiseMax(w);
  }
}

std::unique_ptr<MatchingGrid> MatchingGrid::fromSubmap(const ogm2pgbm::Submap& submap, const MatchingGridOptions& options) {
  const ogm2pgbm::SubmapGrid& g = submap.grid;
  // Cartographer's layout: x_idx runs along -y from max, y_idx along -x. Our lattice: x along +x, y along +y.
  const int width = g.num_y_cells, height = g.num_x_cells;
  std::vector<int8_t> occ(static_cast<size_t>(width) * height, -1);
  for (int yi = 0; yi < g.num_y_cells; ++yi)
    for (int xi = 0; xi < g.num_x_cells; ++xi) {
      const double p = g.probability(xi, yi);
      if (p < 0.0) continue;
      const int x = width - 1 - yi, y = height - 1 - xi;
      occ[static_cast<size_t>(y) * width + x] = p > options.occupied_probability ? 100 : 0;
    }
  const Eigen::Vector2d origin(g.max_x - width * g.resolution, g.max_y - height * g.resolution);
  const ogm2pgbm::Rigid3 to_world = submap.global_pose * submap.local_pose.inverse();
  const Pose2 grid_to_world(to_world.translation.x(), to_world.translation.y(), to_world.yaw());
  return std::make_unique<MatchingGrid>(width, height, g.resolution, origin, occ, grid_to_world, options);
}

std::unique_ptr<MatchingGrid> MatchingGrid::fromOccupancyMap(const bim_map_server::OccupancyMap& map,
                                                             const MatchingGridOptions& options) {
  return std::make_unique<MatchingGrid>(map.width, map.height, map.resolution, Eigen::Vector2d::Zero(), map.data,
                                        Pose2(map.origin_x, map.origin_y, map.origin_yaw), options);
}

bool MatchingGrid::containsWorld(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d g = world_to_grid_ * p - origin_;
  return g.x() >= 0 && g.y() >= 0 && g.x() < width_ * resolution_ && g.y() < height_ * resolution_;
}

namespace {

// Catmull-Rom weights of the samples at -1, 0, 1, 2 for a point at t in [0, 1) and of their derivatives.
void catmullRomWeights(double t, double w[4], double dw[4]) {
  const double t2 = t * t, t3 = t2 * t;
  w[0] = 0.5 * (-t3 + 2.0 * t2 - t);
  w[1] = 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0);
  w[2] = 0.5 * (-3.0 * t3 + 4.0 * t2 + t);
  w[3] = 0.5 * (t3 - t2);
  dw[0] = 0.5 * (-3.0 * t2 + 4.0 * t - 1.0);
  dw[1] = 0.5 * (9.0 * t2 - 10.0 * t);
  dw[2] = 0.5 * (-9.0 * t2 + 8.0 * t + 1.0);
  dw[3] = 0.5 * (3.0 * t2 - 2.0 * t);
}

}  // namespace

double MatchingGrid::interpolate(double row, double col, double* d_row, double* d_col) const {
  // The scan matcher's inner loop (every point, every iteration): one pass over the 4 x 4 samples for the value
  // and both derivatives.
  if (!(std::isfinite(row) && std::isfinite(col)) || distance_.empty()) {
    if (d_row) *d_row = 0.0;
    if (d_col) *d_col = 0.0;
    return distance_.empty() ? 0.0 : distance_.front();
  }
  const double fr = std::floor(row), fc = std::floor(col);
  // Far outside the lattice every sample is a border sample: clamp before converting (no int overflow).
  const int r0 = static_cast<int>(std::clamp(fr, -2.0, static_cast<double>(sd_height_))) - 1;
  const int c0 = static_cast<int>(std::clamp(fc, -2.0, static_cast<double>(sd_width_))) - 1;
  double wr[4], dwr[4], wc[4], dwc[4];
  catmullRomWeights(row - fr, wr, dwr);
  catmullRomWeights(col - fc, wc, dwc);
  int rows[4], cols[4];
  for (int k = 0; k < 4; ++k) {
    rows[k] = std::clamp(r0 + k, 0, sd_height_ - 1);
    cols[k] = std::clamp(c0 + k, 0, sd_width_ - 1);
  }
  double value = 0.0, v_row = 0.0, v_col = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double* line = distance_.data() + static_cast<size_t>(rows[i]) * sd_width_;
    double f = 0.0, df = 0.0;  // along the row: value and derivative across columns
    for (int j = 0; j < 4; ++j) {
      const double p = line[cols[j]];
      f += wc[j] * p;
      df += dwc[j] * p;
    }
    value += wr[i] * f;
    v_row += dwr[i] * f;
    v_col += wr[i] * df;
  }
  if (d_row) *d_row = v_row;
  if (d_col) *d_col = v_col;
  return value;
}

double MatchingGrid::signedDistanceAt(const Eigen::Vector2d& world) const {
  const Eigen::Vector2d g = world_to_grid_ * world - origin_;
  const int x = std::clamp(static_cast<int>(std::floor(g.x() / sd_resolution_)), 0, sd_width_ - 1);
  const int y = std::clamp(static_cast<int>(std::floor(g.y() / sd_resolution_)), 0, sd_height_ - 1);
  return distance_[static_cast<size_t>(y) * sd_width_ + x];
}

double MatchingGrid::wallDistanceAt(const Eigen::Vector2d& world) const {
  const Eigen::Vector2d g = world_to_grid_ * world - origin_;
  const int x = static_cast<int>(std::floor(g.x() / resolution_));
  const int y = static_cast<int>(std::floor(g.y() / resolution_));
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return 1e9;
  return wall_distance_[static_cast<size_t>(y) * width_ + x];
}

double MatchingGrid::depthBeyondFreeAt(const Eigen::Vector2d& world) const {
  const Eigen::Vector2d g = world_to_grid_ * world - origin_;
  const int x = static_cast<int>(std::floor(g.x() / resolution_));
  const int y = static_cast<int>(std::floor(g.y() / resolution_));
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return std::numeric_limits<double>::infinity();
  return beyond_depth_[static_cast<size_t>(y) * width_ + x];
}

bool MatchingGrid::wallDirectionAt(const Eigen::Vector2d& world, double* direction, double* coherence) const {
  const Eigen::Vector2d g = world_to_grid_ * world - origin_;
  const int x = static_cast<int>(std::floor(g.x() / resolution_));
  const int y = static_cast<int>(std::floor(g.y() / resolution_));
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || wall_direction_.empty()) return false;
  const size_t i = static_cast<size_t>(y) * width_ + x;
  *direction = normalizeLineAngle(wall_direction_[i] + grid_to_world_.yaw);
  *coherence = wall_coherence_[i];
  return true;
}

bool MatchingGrid::wallDirectionAlong(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double* direction,
                                      double* coherence) const {
  constexpr int kSamples = 5;
  bool found = false;
  for (int k = 0; k < kSamples; ++k) {
    double d = 0.0, c = 0.0;
    if (!wallDirectionAt(from + (to - from) * (static_cast<double>(k) / (kSamples - 1)), &d, &c)) continue;
    if (!found || c > *coherence) *direction = d, *coherence = c;
    found = true;
  }
  return found;
}

double MatchingGrid::likelihoodAt(const Eigen::Vector2d& world) const {
  const Eigen::Vector2d g = world_to_grid_ * world - origin_;
  const int x = static_cast<int>(std::floor(g.x() / resolution_));
  const int y = static_cast<int>(std::floor(g.y() / resolution_));
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return 0.0;
  return likelihood_[static_cast<size_t>(y) * width_ + x];
}

}  // namespace graph_localizer
