#include "bim_map_server/occupancy_map.h"

#include <algorithm>
#include <cmath>

namespace bim_map_server {

void OccupancyMap::cellCenter(int x, int y, double* wx, double* wy) const {
  const double lx = (x + 0.5) * resolution;
  const double ly = (y + 0.5) * resolution;
  const double c = std::cos(origin_yaw), s = std::sin(origin_yaw);
  *wx = origin_x + c * lx - s * ly;
  *wy = origin_y + s * lx + c * ly;
}

bool OccupancyMap::worldToCell(double wx, double wy, int* x, int* y) const {
  const double dx = wx - origin_x, dy = wy - origin_y;
  const double c = std::cos(origin_yaw), s = std::sin(origin_yaw);
  const double lx = c * dx + s * dy;
  const double ly = -s * dx + c * dy;
  *x = static_cast<int>(std::floor(lx / resolution));
  *y = static_cast<int>(std::floor(ly / resolution));
  return inside(*x, *y);
}

size_t OccupancyMap::count(int8_t value) const {
  return static_cast<size_t>(std::count(data.begin(), data.end(), value));
}

}  // namespace bim_map_server
