// Casts laser beams through an occupancy grid: the one ray caster behind the pose-graph map builder, the
// rosbag simulator and the bench.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bim_map_server/occupancy_map.h"

namespace ogm2pgbm {

// Why a beam stopped.
enum class RayEnd : uint8_t {
  kHit,       // entered an occupied cell: `range` is the distance to that cell's boundary
  kMaxRange,  // travelled max_range through free space (no return)
  kUnknown,   // entered an unknown cell (e.g. outside the building through an opening): no return
  kLeftMap,   // left the grid: no return
};

struct RayResult {
  double range = 0.0;  // m from the origin to where the beam stopped
  RayEnd end = RayEnd::kMaxRange;
  bool hit() const { return end == RayEnd::kHit; }
};

// A moving obstacle seen by the simulated laser (a walking person), as a disc in map coordinates.
struct Disc {
  double x = 0.0, y = 0.0, radius = 0.25;
};

// Distance along the unit direction (dx, dy) from (x, y) to the disc's rim, or -1 when the ray misses it or
// starts inside it.
double rayDiscDistance(double x, double y, double dx, double dy, const Disc& disc);

// A 2D laser's beam layout (sensor_msgs/LaserScan conventions: counter-clockwise from angle_min).
struct LaserSpec {
  int num_beams = 720;
  double angle_min = -3.14159265358979323846;  // rad, first beam relative to the sensor's x axis
  double angle_increment = 2.0 * 3.14159265358979323846 / 720;  // rad
  double range_min = 0.06;  // m
  double range_max = 10.0;  // m

  static LaserSpec fromFieldOfView(int beams, double fov_rad, double range_min, double range_max);
  double angle(int i) const { return angle_min + i * angle_increment; }
};

// Why `beams` beams from `angle_min` at `angle_increment` (a LaserScan's layout) are a layout no laser has
// (non-finite angles, a zero increment, more than a full turn), or "" when they are possible. The localizers skip
// such scans: every point would sit at a wrong angle.
std::string beamLayoutProblem(double angle_min, double angle_increment, size_t beams);

// Exact grid traversal (Amanatides & Woo) over a precomputed cell classification, skipping blocks of
// 16 x 16 cells that are entirely free in one step (large open areas at 0.01 m cost a fraction of the cells
// they span). Thread-safe: const.
class RayCaster {
 public:
  // Values >= occupied_min are walls, 0..free_max free, everything else unknown.
  explicit RayCaster(const bim_map_server::OccupancyMap& map, int free_max = 19, int occupied_min = 65);

  // One beam from world point (x, y) in direction `angle` (world frame, rad), clipped at max_range.
  RayResult cast(double x, double y, double angle, double max_range) const;

  // One beam that can also be blocked by discs (people). Discs containing the origin are ignored.
  RayResult cast(double x, double y, double angle, double max_range, const std::vector<Disc>& discs) const;

  // A whole scan from a sensor at (x, y, yaw); results in beam order.
  std::vector<RayResult> scan(double x, double y, double yaw, const LaserSpec& spec,
                              const std::vector<Disc>& discs = {}) const;

  const bim_map_server::OccupancyMap& map() const { return map_; }
  bool isFree(int cx, int cy) const { return map_.inside(cx, cy) && cls_[map_.index(cx, cy)] == kFreeCell; }
  bool isOccupied(int cx, int cy) const { return map_.inside(cx, cy) && cls_[map_.index(cx, cy)] == kOccupiedCell; }

 private:
  enum : uint8_t { kFreeCell = 0, kOccupiedCell = 1, kUnknownCell = 2 };
  static constexpr int kBlockShift = 4;  // 16 x 16 cells per block
  const bim_map_server::OccupancyMap& map_;
  std::vector<uint8_t> cls_;
  std::vector<uint8_t> block_free_;  // 1 where every cell of the block is free
  int blocks_x_ = 0, blocks_y_ = 0;
  double cos_yaw_, sin_yaw_;
};

}  // namespace ogm2pgbm
