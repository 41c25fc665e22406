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
  // The same along the unit direction (dx, dy).
  ogm2pgbm::RayResult cast(double x, double y, double dx, double dy, double max_range) const;

 private:
  int width_ = 0, height_ = 0;
  double origin_x_ = 0.0, origin_y_ = 0.0, resolution_ = 1.0;
  std::vector<float> free_distance_;  // per cell: distance [cells] from its centre to the nearest non-free centre
  std::vector<uint8_t> occupied_;     // per cell: 1 wall, 0 otherwise (free or unknown)
};

}  // namespace gmcl_handoff
