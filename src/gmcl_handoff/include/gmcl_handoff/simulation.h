// Synthetic robot runs for the tests, the benchmark and the test bags: a coverage path through the
// building (ogm2pgbm's planner), ray-cast scans (ogm2pgbm's RayCaster), drifting odometry
// (ogm2pgbm::simulateOdometry), optional furniture the map does not know and a kidnapping.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "gmcl_handoff/range_scan.h"
#include "ogm2pgbm/motion.h"
#include "ogm2pgbm/ray_caster.h"
#include "ogm2pgbm/waypoints.h"

namespace gmcl_handoff::sim {

struct SimulationOptions {
  // The bench's LiDAR: Hokuyo UST-10LX, 270 deg, 1081 beams, 0.06-10 m.
  ogm2pgbm::LaserSpec laser = ogm2pgbm::LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0);
  ogm2pgbm::Pose2D laser_mount{0.15, 0.0, 0.0};  // laser in base_link
  double speed = 1.0;             // m/s along the path (the paper's Summit XL)
  double angular_speed = 1.0;     // rad/s for turns on the spot
  double start_time = 100.0;      // s, stamp of the first scan
  double duration = 60.0;         // s of driving
  size_t start_index = 0;         // first pose on the path
  ogm2pgbm::OdometryNoise odometry{0.01, 0.002, 0.005, 0.002, 7};  // AMCL-style variance coefficients
  double range_noise = 0.01;      // m, std. dev. of the range of each return
  double kidnap_time = -1.0;      // s after the start; < 0: no kidnapping
  double kidnap_distance = 8.0;   // m: the true pose jumps this far along the path (odometry does not notice)
  uint64_t seed = 1;
};

struct Step {
  double t = 0.0;
  ogm2pgbm::Pose2D truth;   // base_link in the map
  ogm2pgbm::Pose2D odom;    // base_link in odom
  std::vector<float> ranges;  // +Inf = no return
};

struct Run {
  ogm2pgbm::LaserSpec laser;
  ogm2pgbm::Pose2D laser_mount;
  std::vector<Step> steps;
  size_t kidnap_step = std::numeric_limits<size_t>::max();  // first step after the jump
};

// Poses every `spacing` m along a coverage path of the largest free region (turns on the spot included).
// Throws std::runtime_error when the map has no usable free space.
std::vector<ogm2pgbm::Pose2D> coveragePath(const bim_map_server::OccupancyMap& map, double spacing = 0.1);

// Drives `path` from options.start_index for options.duration, casting scans in `world`.
Run simulate(const bim_map_server::OccupancyMap& world, const std::vector<ogm2pgbm::Pose2D>& path,
             const SimulationOptions& options);

// A copy of `map` with `count` occupied boxes (0.3-1.2 m) in its free space, none within `keep_clear` m
// of the path: the furniture a BIM model does not contain.
bim_map_server::OccupancyMap addFurniture(const bim_map_server::OccupancyMap& map, int count,
                                          const std::vector<ogm2pgbm::Pose2D>& path, double keep_clear, uint64_t seed);

// A step's scan as the filter takes it.
RangeScan toRangeScan(const Run& run, const Step& step);

// A square ("office") map of width x height cells at `resolution`, rooms of `room` m along a corridor
// grid with doors: a large synthetic building for the benchmark.
bim_map_server::OccupancyMap syntheticOffice(int cells, double resolution, double room, uint64_t seed);

// A mirror-symmetric office floor: a corridor along x through a stair core at the origin, a wing of
// identical offices (doors onto the corridor) on either side; each wing is mirror-symmetric about the
// corridor and the floor about the core, so the floor turned by 180 degrees about the origin is the same
// floor: a robot in one wing sees exactly what it would see at the turned pose in the other. One
// asymmetric feature: an alcove in the far end wall of the +x wing's corridor. Every edge lies on a cell
// boundary and the origin on a cell corner, so the grid itself is symmetric.
struct MirrorFloor {
  struct Box {
    double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool contains(double x, double y, double margin = 0.0) const {
      return x >= x0 - margin && x <= x1 + margin && y >= y0 - margin && y <= y1 + margin;
    }
  };
  bim_map_server::OccupancyMap map;
  double wing_end = 0.0;  // x of the corridor's end walls (+-), the alcove lies beyond +wing_end
  double corridor_half_width = 1.0;
  Box feature;            // the alcove's free space (+x wing)
  Box mirror;             // where its image would be in the -x wing (its end wall there is plain)
};
MirrorFloor mirrorFloor(int offices_per_wing_side = 4, double resolution = 0.05);

// A drive down the corridor of one wing of `floor`, from near the core to 1.2 m short of the far end
// (odd seeds in the +x wing, the feature's; even seeds in the -x wing), the start and the lateral offset
// drawn from the seed; the rest of the options from `base`.
struct MirrorRun {
  Run run;
  bool plus_wing = true;
  // Per step: some beam of the true scan ends in the alcove (+x wing) or on the plain end wall where its
  // image would be (-x wing): from then on the scans can tell the wings apart.
  std::vector<bool> seen;
};
MirrorRun mirrorRun(const MirrorFloor& floor, uint64_t seed, const SimulationOptions& base = {});

}  // namespace gmcl_handoff::sim
