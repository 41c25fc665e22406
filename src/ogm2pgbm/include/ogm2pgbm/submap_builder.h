// Builds Cartographer-style submaps (probability grids) from scans taken at known poses.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/pose_graph_map.h"
#include "ogm2pgbm/waypoints.h"

namespace ogm2pgbm {

// How a submap's cells get their probabilities.
enum class GridModel {
  // What the map states: every cell a submap's scans touch takes the reference map's class there, walls at
  // Cartographer's maximum p 0.9 and free space at its minimum p 0.1; cells the scans never touched, and cells
  // the reference does not know, stay unknown. Cartographer renders and matches such a grid as the building.
  kKnown,
  // Simulated insertion, as Cartographer's ProbabilityGridRangeDataInserter2D: hit/miss odds updates per scan.
  // A SLAM-like map: a wall hit by a few beams stays near p 0.6, free space crossed by few beams near 0.45.
  kInsertion,
};

struct SubmapOptions {
  double resolution = 0.05;      // m per submap cell (Cartographer's default; the pipeline defaults to the map's)
  // Corner of the cell lattice all submaps share [m, map frame]; the pipeline puts it on the map's origin so
  // submap cells coincide with map cells at equal resolution.
  Eigen::Vector2d lattice_origin = Eigen::Vector2d::Zero();
  int num_range_data = 90;       // scans after which the next submap starts; each submap then holds up to
                                 // 2 x num_range_data scans, consecutive submaps share half of them
                                 // (Cartographer's trajectory_builder_2d.submaps.num_range_data)
  GridModel grid_model = GridModel::kKnown;  // kKnown needs SubmapBuildInput::reference
  double hit_probability = 0.55;   // kInsertion: Cartographer's range_data_inserter hit_probability
  double miss_probability = 0.49;  // ... miss_probability
  double translation_weight = 5e2; // INTRA_SUBMAP constraint weights (Cartographer's matcher weights)
  double rotation_weight = 1.6e3;
};

// One scan in the map frame: where the sensor was, where beams returned, and where beams ended without
// a return (free space up to there, e.g. at max range or where the beam left the building).
struct RangeData {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> returns;
  std::vector<Eigen::Vector2d> misses;
};

// The reference map classified on the submap lattice: what a kKnown submap copies into the cells its scans touch.
// A lattice cell is a wall where any part of the map inside it is a wall (a thin wall survives a coarser lattice),
// else free where any part is free, else unknown. Cell (ix, iy) covers lattice_origin + [ix, ix+1) x [iy, iy+1)
// times the resolution, as in ProbabilityGridBuilder.
class LatticeReference {
 public:
  enum Class : uint8_t { kUnknown = 0, kFree = 1, kWall = 2 };
  LatticeReference() = default;
  // Map values >= occupied_min are walls, 0..free_max free (the ray caster's classes).
  static LatticeReference fromMap(const bim_map_server::OccupancyMap& map, double resolution,
                                  const Eigen::Vector2d& lattice_origin, int free_max = 19, int occupied_min = 65);
  Class at(int ix, int iy) const {
    ix -= x0_, iy -= y0_;
    if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return kUnknown;
    return static_cast<Class>(cls_[static_cast<size_t>(iy) * nx_ + ix]);
  }
  double resolution() const { return resolution_; }
  const Eigen::Vector2d& latticeOrigin() const { return lattice_origin_; }

 private:
  double resolution_ = 0.0;
  Eigen::Vector2d lattice_origin_ = Eigen::Vector2d::Zero();
  int x0_ = 0, y0_ = 0, nx_ = 0, ny_ = 0;  // lattice index of the first cell, and the extent
  std::vector<uint8_t> cls_;
};

// Hit/miss odds updates on a dense grid over a known box, as Cartographer's ProbabilityGridRangeDataInserter2D:
// each scan updates a cell at most once (hits first), the first update of an unknown cell sets it to the hit or
// miss probability, later ones multiply the odds; probabilities stay within [0.1, 0.9]. Cells lie on a lattice
// anchored at `lattice_origin` (cell i covers lattice_origin + [i, i+1) * resolution) so all submaps line up.
// With a `reference` (GridModel::kKnown) the same traversal only decides which cells the scans touch: each such
// cell takes the reference's class (wall p 0.9, free p 0.1, unknown stays unknown) and the odds are not used.
class ProbabilityGridBuilder {
 public:
  ProbabilityGridBuilder(double resolution, const Eigen::Vector2d& min_corner, const Eigen::Vector2d& max_corner,
                         double hit_probability, double miss_probability,
                         const Eigen::Vector2d& lattice_origin = Eigen::Vector2d::Zero(),
                         const LatticeReference* reference = nullptr);
  void insert(const RangeData& scan);
  // The grid cropped to its observed cells, in Cartographer's layout (cells indexed from `max`).
  SubmapGrid finish() const;

 private:
  void update(int ix, int iy, bool hit);
  double resolution_;
  Eigen::Vector2d lattice_origin_;
  int x0_, y0_;  // lattice index of the dense grid's first cell
  int nx_, ny_;
  std::vector<float> p_;       // probability, 0 = unknown
  std::vector<uint32_t> seen_; // scan stamp of the last update
  uint32_t stamp_ = 0;
  float hit_odds_, miss_odds_, hit_p_, miss_p_;
  const LatticeReference* reference_ = nullptr;
};

// The frozen pose-graph map of one trajectory: submaps, nodes and INTRA_SUBMAP constraints from scans at
// known poses. `segments` splits the node sequence where the trajectory jumps (separate free-space parts):
// no submap spans a jump.
struct SubmapBuildInput {
  std::vector<Pose2D> poses;          // node poses in the map frame (robot = sensor frame)
  std::vector<RangeData> scans;       // one per pose, in the map frame
  std::vector<std::vector<Eigen::Vector3f>> node_points;  // per pose, in the robot frame
  std::vector<int64_t> timestamps;    // per pose, Cartographer ticks
  std::vector<size_t> segment_starts; // index of the first pose of each segment (0 first)
  // GridModel::kKnown: the map the cells are set from, on the lattice of SubmapOptions (resolution, lattice_origin).
  const LatticeReference* reference = nullptr;
};

class SubmapBuilder {
 public:
  explicit SubmapBuilder(const SubmapOptions& options = {}, int threads = 1) : options_(options), threads_(threads) {}
  PoseGraphMap build(const SubmapBuildInput& input) const;
  // The node ranges [first, last) of each submap for a segment of `count` scans starting at `offset`.
  std::vector<std::pair<size_t, size_t>> submapRanges(size_t offset, size_t count) const;

 private:
  SubmapOptions options_;
  int threads_;  // submaps are built in parallel; 0 = all cores
};

}  // namespace ogm2pgbm
