// Maps and scans shared by the core tests: known rooms, the original project's office, ray-cast scans.
#pragma once

#include <cmath>
#include <limits>
#include <string>

#include "bim_map_server/map_io.h"
#include "bim_map_server/occupancy_map.h"
#include "gmcl_handoff/range_scan.h"
#include "ogm2pgbm/ray_caster.h"

namespace gmcl_handoff::test {

inline std::string ogmEmptyYaml() { return std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml"; }

// A free disc of `radius` m inside occupied cells (unknown beyond), centred on the world origin.
inline bim_map_server::OccupancyMap circularRoom(double radius, double res) {
  const int n = static_cast<int>(std::ceil(2.0 * (radius + 0.5) / res));
  bim_map_server::OccupancyMap m(n, n, res, -n * res / 2, -n * res / 2, bim_map_server::kUnknown);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      double wx, wy;
      m.cellCenter(x, y, &wx, &wy);
      const double r = std::hypot(wx, wy);
      if (r < radius) m.at(x, y) = bim_map_server::kFree;
      else if (r < radius + 0.2) m.at(x, y) = bim_map_server::kOccupied;
    }
  return m;
}

// A free w x h m rectangle with 0.2 m walls, its centre at the world origin.
inline bim_map_server::OccupancyMap rectangularRoom(double w, double h, double res) {
  const int nx = static_cast<int>(std::lround((w + 1.0) / res)), ny = static_cast<int>(std::lround((h + 1.0) / res));
  bim_map_server::OccupancyMap m(nx, ny, res, -nx * res / 2, -ny * res / 2, bim_map_server::kUnknown);
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      double wx, wy;
      m.cellCenter(x, y, &wx, &wy);
      const double ex = std::abs(wx) - w / 2, ey = std::abs(wy) - h / 2;
      if (ex < 0 && ey < 0) m.at(x, y) = bim_map_server::kFree;
      else if (ex < 0.2 && ey < 0.2) m.at(x, y) = bim_map_server::kOccupied;
    }
  return m;
}

// The bench's Hokuyo UST-10LX.
inline ogm2pgbm::LaserSpec ust10lx() {
  return ogm2pgbm::LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
}

// An exact scan of the laser at (x, y, yaw) in the map frame, mounted at the base origin.
inline RangeScan castScan(const ogm2pgbm::RayCaster& caster, double x, double y, double yaw,
                          const ogm2pgbm::LaserSpec& spec) {
  RangeScan s;
  s.angle_min = spec.angle_min;
  s.angle_increment = spec.angle_increment;
  s.range_min = spec.range_min;
  s.range_max = spec.range_max;
  for (const auto& r : caster.scan(x, y, yaw, spec))
    s.ranges.push_back(r.hit() && r.range < spec.range_max ? static_cast<float>(r.range)
                                                           : std::numeric_limits<float>::infinity());
  return s;
}

}  // namespace gmcl_handoff::test
