#include "gmcl_handoff/beam_caster.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

using ogm2pgbm::RayResult;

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

void BeamCaster::cast(double x, double y, const double* dx, const double* dy, const double* max_range, size_t n,
                      ogm2pgbm::RayResult* out) const {
  using ogm2pgbm::RayEnd;
  const double gx = (x - origin_x_) / resolution_, gy = (y - origin_y_) / resolution_;
  const float* dist = free_distance_.data();
  const double w = width_, h = height_;
  constexpr int kLanes = 4;
  size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    double t[kLanes] = {0.0, 0.0, 0.0, 0.0}, reach[kLanes];
    bool active[kLanes];
    for (int l = 0; l < kLanes; ++l) reach[l] = max_range[i + l] / resolution_, active[l] = true;
    int left = kLanes;
    while (left > 0) {
      for (int l = 0; l < kLanes; ++l) {
        if (!active[l]) continue;
        RayResult* o = &out[i + l];
        if (!(t[l] < reach[l])) {
          *o = {max_range[i + l], RayEnd::kMaxRange}, active[l] = false, --left;
          continue;
        }
        const double px = gx + t[l] * dx[i + l], py = gy + t[l] * dy[i + l];
        if (!(px >= 0.0 && py >= 0.0 && px < w && py < h)) {
          *o = {t[l] * resolution_, RayEnd::kLeftMap}, active[l] = false, --left;
          continue;
        }
        const size_t c = static_cast<size_t>(static_cast<int>(py)) * width_ + static_cast<int>(px);
        const float d = dist[c];
        if (d <= 0.0f) {
          *o = {t[l] * resolution_, occupied_[c] ? RayEnd::kHit : RayEnd::kUnknown}, active[l] = false, --left;
          continue;
        }
        t[l] += d > 1.92f ? d - 1.42f : 0.5f;
      }
    }
  }
  for (; i < n; ++i) out[i] = cast(x, y, dx[i], dy[i], max_range[i]);
}

}  // namespace gmcl_handoff
