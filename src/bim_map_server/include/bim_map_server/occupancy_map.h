// A 2D occupancy grid in ROS map conventions, free of ROS types so every package's core can use it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace bim_map_server {

// Cell values as in nav_msgs/OccupancyGrid: 0 free, 100 occupied, -1 unknown, 1..99 graded (mode: scale).
constexpr int8_t kFree = 0;
constexpr int8_t kOccupied = 100;
constexpr int8_t kUnknown = -1;

// How a map_server image is interpreted (the yaml's `mode`).
enum class MapMode { kTrinary, kScale, kRaw };

// An occupancy grid: cell (x, y) covers world [origin + x*res, origin + (x+1)*res) along each axis
// (before origin_yaw is applied). Rows run from the origin (the image's last row) upwards, as in
// nav_msgs/OccupancyGrid.data.
struct OccupancyMap {
  double resolution = 0.05;  // m per cell
  double origin_x = 0.0;     // world pose of the lower-left corner of cell (0, 0) [m, m, rad]
  double origin_y = 0.0;
  double origin_yaw = 0.0;
  int width = 0;   // cells along x
  int height = 0;  // cells along y
  std::vector<int8_t> data;  // row-major, index = y * width + x

  OccupancyMap() = default;
  OccupancyMap(int w, int h, double res, double ox, double oy, int8_t fill = kUnknown)
      : resolution(res), origin_x(ox), origin_y(oy), width(w), height(h),
        data(static_cast<size_t>(w) * static_cast<size_t>(h), fill) {}

  bool empty() const { return width <= 0 || height <= 0; }
  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  size_t index(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  int8_t at(int x, int y) const { return data[index(x, y)]; }
  int8_t& at(int x, int y) { return data[index(x, y)]; }

  // World coordinates of a cell centre and the cell containing a world point (origin_yaw honoured).
  void cellCenter(int x, int y, double* wx, double* wy) const;
  bool worldToCell(double wx, double wy, int* x, int* y) const;

  size_t count(int8_t value) const;
};

}  // namespace bim_map_server
