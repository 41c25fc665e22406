#include "gmcl_handoff/beam_caster.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gmcl_handoff {

BeamCaster::BeamCaster(const bim_map_server::OccupancyMap& map, int free_max, int occupied_min)
    : width_(map.width),
      height_(map.height),
      origin_x_(map.origin_x),
      origin_y_(map.origin_y),
      resolution_(map.resolution) {
  if (std::abs(map.origin_yaw) > 1e-9) throw std::invalid_argument("BeamCaster: the map's origin is rotated");
  cv::Mat free(height_, width_, CV_8UC1);
  occupied_.assign(map.data.size(), 0);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const int v = map.at(x, y);
      free.at<uint8_t>(y, x) = v >= 0 && v <= free_max ? 255 : 0;
      occupied_[map.index(x, y)] = v >= occupied_min ? 1 : 0;
    }
  cv::Mat dist;
  cv::distanceTransform(free, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  free_distance_.assign(dist.ptr<float>(0), dist.ptr<float>(0) + map.data.size());
}

ogm2pgbm::RayResult BeamCaster::cast(double x, double y, double dx, double dy, double max_range) const {
  using ogm2pgbm::RayEnd;
  const double gx = (x - origin_x_) / resolution_, gy = (y - origin_y_) / resolution_;
  const double reach = max_range / resolution_;
  // A point lies within 0.71 cells of its cell's centre and so does the nearest non-free cell's area:
  // a step of (distance - 1.42) cells cannot cross it; near walls, half-cell steps.
  const float* dist = free_distance_.data();
  const double w = width_, h = height_;
  double t = 0.0;
  while (t < reach) {
    const double px = gx + t * dx, py = gy + t * dy;
    if (!(px >= 0.0 && py >= 0.0 && px < w && py < h)) return {t * resolution_, RayEnd::kLeftMap};
    const size_t i = static_cast<size_t>(static_cast<int>(py)) * width_ + static_cast<int>(px);  // px, py >= 0
    const float d = dist[i];
    if (d <= 0.0f) return {t * resolution_, occupied_[i] ? RayEnd::kHit : RayEnd::kUnknown};
    t += d > 1.92f ? d - 1.42f : 0.5f;
  }
  return {max_range, RayEnd::kMaxRange};
}

}  // namespace gmcl_handoff
