// Approximate beam casting for the beam model's likelihood: sphere tracing over a distance field of the
// map's non-free cells. A particle filter evaluates millions of short beams per update (particles ×
// optimal-filter samples × beams); stepping by the free distance around each point visits a handful of
// points per beam instead of every cell (ogm2pgbm's exact RayCaster stays the reference for the match
// score and simulation). The hit is found within half a cell.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/ray_caster.h"

namespace gmcl_handoff {

class BeamCaster {
 public:
  // Cells >= occupied_min are walls, 0..free_max free, everything else unknown (as ogm2pgbm::RayCaster).
  explicit BeamCaster(const bim_map_server::OccupancyMap& map, int free_max = 19, int occupied_min = 65);

  // The beam from (x, y) along `angle` [rad, map frame] up to max_range [m]: where it first enters a wall
  // (kHit) or unknown space (kUnknown), leaves the grid (kLeftMap), or max_range (kMaxRange).
  ogm2pgbm::RayResult cast(double x, double y, double angle, double max_range) const {
    return cast(x, y, std::cos(angle), std::sin(angle), max_range);
  }
  // The same along the unit direction (dx, dy). Inline: the beam model calls it for every beam of every
  // particle.
  ogm2pgbm::RayResult cast(double x, double y, double dx, double dy, double max_range) const {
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

  // `n` beams from one origin (x, y) along the unit directions (dx[i], dy[i]), each up to max_range[i], into
  // out[i]: the same results as one cast each, traced four at a time (each step waits for its distance
  // lookup; four independent beams keep the processor busy meanwhile).
  void cast(double x, double y, const double* dx, const double* dy, const double* max_range, size_t n,
            ogm2pgbm::RayResult* out) const;

 private:
  int width_ = 0, height_ = 0;
  double origin_x_ = 0.0, origin_y_ = 0.0, resolution_ = 1.0;
  std::vector<float> free_distance_;  // per cell: distance [cells] from its centre to the nearest non-free centre
  std::vector<uint8_t> occupied_;     // per cell: 1 wall, 0 otherwise (free or unknown)
};

}  // namespace gmcl_handoff
