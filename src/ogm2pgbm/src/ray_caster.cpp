#include "ogm2pgbm/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ogm2pgbm {

std::string beamLayoutProblem(double angle_min, double angle_increment, size_t beams) {
  if (!std::isfinite(angle_min) || !std::isfinite(angle_increment))
    return "the scan's angle_min or angle_increment is not finite";
  if (angle_increment == 0.0 && beams > 1) return "the scan's angle_increment is 0";
  if (std::abs(angle_increment) * (beams > 1 ? beams - 1 : 0) > 2.0 * M_PI + 1e-3)
    return "the scan covers more than 360 degrees";
  return "";
}

LaserSpec LaserSpec::fromFieldOfView(int beams, double fov_rad, double range_min, double range_max) {
  LaserSpec s;
  s.num_beams = beams;
  s.range_min = range_min;
  s.range_max = range_max;
  const bool full_circle = fov_rad >= 2.0 * M_PI - 1e-9;
  // A full circle has no duplicate last beam; a partial field of view includes both ends.
  s.angle_increment = full_circle ? 2.0 * M_PI / beams : (beams > 1 ? fov_rad / (beams - 1) : 0.0);
  s.angle_min = full_circle ? -M_PI : -fov_rad / 2.0;
  return s;
}

RayCaster::RayCaster(const bim_map_server::OccupancyMap& map, int free_max, int occupied_min)
    : map_(map), cls_(map.data.size()), cos_yaw_(std::cos(map.origin_yaw)), sin_yaw_(std::sin(map.origin_yaw)) {
  for (size_t i = 0; i < map.data.size(); ++i) {
    const int v = map.data[i];
    cls_[i] = v >= occupied_min ? kOccupiedCell : (v >= 0 && v <= free_max ? kFreeCell : kUnknownCell);
  }
  blocks_x_ = (map.width + (1 << kBlockShift) - 1) >> kBlockShift;
  blocks_y_ = (map.height + (1 << kBlockShift) - 1) >> kBlockShift;
  block_free_.assign(static_cast<size_t>(blocks_x_) * blocks_y_, 1);
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x)
      if (cls_[map_.index(x, y)] != kFreeCell) block_free_[static_cast<size_t>(y >> kBlockShift) * blocks_x_ + (x >> kBlockShift)] = 0;
  // Blocks cut by the map edge count as not free, so the edge is found cell by cell.
  for (int by = 0; by < blocks_y_; ++by)
    for (int bx = 0; bx < blocks_x_; ++bx)
      if (((bx + 1) << kBlockShift) > map.width || ((by + 1) << kBlockShift) > map.height)
        block_free_[static_cast<size_t>(by) * blocks_x_ + bx] = 0;
}

RayResult RayCaster::cast(double x, double y, double angle, double max_range) const {
  // Work in grid units: the map frame rotated by -origin_yaw, scaled by the resolution.
  const double res = map_.resolution;
  const double dx0 = x - map_.origin_x, dy0 = y - map_.origin_y;
  const double gx = (cos_yaw_ * dx0 + sin_yaw_ * dy0) / res;
  const double gy = (-sin_yaw_ * dx0 + cos_yaw_ * dy0) / res;
  const double a = angle - map_.origin_yaw;
  const double dx = std::cos(a), dy = std::sin(a);
  const double max_t = max_range / res;  // in cells

  int cx = static_cast<int>(std::floor(gx));
  int cy = static_cast<int>(std::floor(gy));
  if (!map_.inside(cx, cy)) return {0.0, RayEnd::kLeftMap};
  const uint8_t c0 = cls_[map_.index(cx, cy)];
  if (c0 == kOccupiedCell) return {0.0, RayEnd::kHit};
  if (c0 == kUnknownCell) return {0.0, RayEnd::kUnknown};

  const int step_x = dx > 0 ? 1 : -1;
  const int step_y = dy > 0 ? 1 : -1;
  const double inf = std::numeric_limits<double>::infinity();
  const double t_delta_x = dx != 0.0 ? std::abs(1.0 / dx) : inf;
  const double t_delta_y = dy != 0.0 ? std::abs(1.0 / dy) : inf;
  double t_max_x = dx != 0.0 ? ((dx > 0 ? (cx + 1 - gx) : (gx - cx)) * t_delta_x) : inf;
  double t_max_y = dy != 0.0 ? ((dy > 0 ? (cy + 1 - gy) : (gy - cy)) * t_delta_y) : inf;
  const int w = map_.width, h = map_.height;
  const uint8_t* cls = cls_.data();
  const int block = 1 << kBlockShift;
  double t_cur = 0.0;  // where the ray entered the current cell [cells]
  while (true) {
    // Inside an all-free block: move on to the cell where the ray leaves it (every cell before is free).
    if (block_free_[static_cast<size_t>(cy >> kBlockShift) * blocks_x_ + (cx >> kBlockShift)]) {
      const int bx0 = (cx >> kBlockShift) << kBlockShift, by0 = (cy >> kBlockShift) << kBlockShift;
      const double tx = dx > 0 ? (bx0 + block - gx) / dx : (dx < 0 ? (bx0 - gx) / dx : inf);
      const double ty = dy > 0 ? (by0 + block - gy) / dy : (dy < 0 ? (by0 - gy) / dy : inf);
      const double t_exit = std::min(tx, ty);
      if (t_exit >= max_t) return {max_range, RayEnd::kMaxRange};
      // Advance the traversal to parameter te (just before the exit) by counting the boundary crossings on
      // each axis with the traversal's own arithmetic, so its state stays exactly what stepping would give.
      const double te = t_exit - 1e-6 * (1.0 + t_exit);
      if (te - t_cur > 1.5) {
        if (t_max_x <= te) {
          const double k = std::floor((te - t_max_x) / t_delta_x) + 1.0;
          cx += step_x * static_cast<int>(k);
          t_max_x += k * t_delta_x;
        }
        if (t_max_y <= te) {
          const double k = std::floor((te - t_max_y) / t_delta_y) + 1.0;
          cy += step_y * static_cast<int>(k);
          t_max_y += k * t_delta_y;
        }
      }
    }
    double t;
    if (t_max_x < t_max_y) {
      t = t_max_x;
      t_max_x += t_delta_x;
      cx += step_x;
    } else {
      t = t_max_y;
      t_max_y += t_delta_y;
      cy += step_y;
    }
    t_cur = t;
    if (t >= max_t) return {max_range, RayEnd::kMaxRange};
    if (cx < 0 || cy < 0 || cx >= w || cy >= h) return {t * res, RayEnd::kLeftMap};
    const uint8_t c = cls[static_cast<size_t>(cy) * w + cx];
    if (c == kOccupiedCell) return {t * res, RayEnd::kHit};
    if (c == kUnknownCell) return {t * res, RayEnd::kUnknown};
  }
}

double rayDiscDistance(double x, double y, double dx, double dy, const Disc& d) {
  // Nearest intersection of the ray with the circle, if it lies in front of the origin.
  const double ox = x - d.x, oy = y - d.y;
  const double c = ox * ox + oy * oy - d.radius * d.radius;
  if (c <= 0.0) return -1.0;  // origin inside the disc
  const double b = ox * dx + oy * dy;
  const double disc = b * b - c;
  if (disc < 0.0) return -1.0;
  const double t = -b - std::sqrt(disc);
  return t > 0.0 ? t : -1.0;
}

RayResult RayCaster::cast(double x, double y, double angle, double max_range, const std::vector<Disc>& discs) const {
  RayResult r = cast(x, y, angle, max_range);
  const double dx = std::cos(angle), dy = std::sin(angle);
  for (const Disc& d : discs) {
    const double t = rayDiscDistance(x, y, dx, dy, d);
    if (t > 0.0 && t < r.range) r = {t, RayEnd::kHit};
  }
  return r;
}

std::vector<RayResult> RayCaster::scan(double x, double y, double yaw, const LaserSpec& spec,
                                       const std::vector<Disc>& discs) const {
  std::vector<RayResult> out(spec.num_beams);
  for (int i = 0; i < spec.num_beams; ++i) {
    const double a = yaw + spec.angle(i);
    out[i] = discs.empty() ? cast(x, y, a, spec.range_max) : cast(x, y, a, spec.range_max, discs);
  }
  return out;
}

}  // namespace ogm2pgbm
