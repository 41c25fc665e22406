// A map grid prepared for scan matching: truncated signed distance to the walls for Ceres (bicubic), a hit
// likelihood for scoring and branch and bound.
#pragma once

#include <ceres/jet.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "graph_localizer/pose2.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace graph_localizer {

struct MatchingGridOptions {
  // Signed distances saturate (d' = t·tanh(d/t), flat beyond plateau_factor truncations) at this truncation
  // [m]: scan points farther from any wall (furniture, people, clutter not in the BIM) stop pulling on the pose.
  double truncation = 0.03;  // bench S2/S3: 0.15 let furniture and shifted walls pull the pose (0.08: 6.1 cm, 0.05: 4.9 cm in S2-2; 0.03 with wall directions, see README)
  // Width [m] of the hit likelihood exp(-d²/2σ²) used to score a pose (and by branch and bound).
  double likelihood_sigma = 0.05;
  // Wall directions (wallDirectionAt) are computed only where the lines are matched: the frozen map's merged
  // grid (two floats per cell; the local submap, rebuilt every few scans, does without).
  bool wall_directions = false;
  // The signed distance Ceres matches against is stored on a lattice at least distance_resolution [m] fine (the
  // map's cells split evenly; finer maps keep their cells: memory), and is exactly ±truncation farther than
  // plateau_factor x truncation from the free space's boundary.
  // Bicubic interpolation reaches two lattice cells: on the map's 5 cm cells a scan point 10 cm inside a thick
  // wall still felt the wall's far face, and a partition built 12.5 cm off its BIM position (bench S2's office)
  // drew the pose onto that far face, 10 cm off. Bench (16 runs, 3 seeds): S2 mean 4.07 -> 3.03 cm, S3 3.64 ->
  // 2.98 cm (README). 0 and 0: the plain tanh on the map's cells.
  double distance_resolution = 0.025;
  double plateau_factor = 1.0;
  // Cells with occupancy probability above this are walls.
  double occupied_probability = 0.5;
};

// One grid in its own frame (`gridToWorld()` places it in the map frame). The signed distance is taken to the
// boundary of the known free space, i.e. to the wall surfaces seen from the free side: positive in free
// space, negative beyond it. Unobserved cells count as beyond: a submap knows only the first row of a wall, and
// treating the unknown wall interior as free would give every wall a second surface one cell behind the first
// (a local minimum that lets scans sink a cell into walls). Stored at cell centres, interpolated bicubically.
// Scoring and branch and bound use the distance to wall cells instead (unknown space must not attract scans).
class MatchingGrid {
 public:
  // `occupancy[y * width + x]`: 100 wall, 0 free, -1 unknown (treated as free: no wall there). Cell (0, 0)'s
  // lower-left corner is at `origin` in the grid frame.
  MatchingGrid(int width, int height, double resolution, const Eigen::Vector2d& origin,
               const std::vector<int8_t>& occupancy, const Pose2& grid_to_world, const MatchingGridOptions& options);

  static std::unique_ptr<MatchingGrid> fromSubmap(const ogm2pgbm::Submap& submap, const MatchingGridOptions& options);
  static std::unique_ptr<MatchingGrid> fromOccupancyMap(const bim_map_server::OccupancyMap& map,
                                                        const MatchingGridOptions& options);

  // Truncated signed distance [m] at a point of the grid frame, for doubles and Ceres' Jets (value and gradient
  // from one bicubic evaluation).
  double signedDistance(double gx, double gy) const {
    return interpolate((gy - origin_.y()) / sd_resolution_ - 0.5, (gx - origin_.x()) / sd_resolution_ - 0.5, nullptr,
                       nullptr);
  }
  template <int N>
  ceres::Jet<double, N> signedDistance(const ceres::Jet<double, N>& gx, const ceres::Jet<double, N>& gy) const {
    double d_row = 0.0, d_col = 0.0;
    const double value = interpolate((gy.a - origin_.y()) / sd_resolution_ - 0.5,
                                     (gx.a - origin_.x()) / sd_resolution_ - 0.5, &d_row, &d_col);
    return ceres::Jet<double, N>(value, (d_col * gx.v + d_row * gy.v) / sd_resolution_);
  }
  // Signed distance at a map-frame point (nearest cell, no interpolation).
  double signedDistanceAt(const Eigen::Vector2d& world) const;
  // Distance [m] from a map-frame point to the nearest wall cell's surface (nearest cell; 0 in walls; large
  // outside the grid). What the tracking score counts inliers with.
  double wallDistanceAt(const Eigen::Vector2d& world) const;
  // How deep [m] a map-frame point lies beyond the known free space: 0 in free cells, else the distance to the
  // nearest free cell's boundary; infinite outside the grid (a pose-graph map's grid ends at the first row of
  // its outer walls). Not truncated: what "behind a wall" tests use (the signed distance saturates a cell deep).
  double depthBeyondFreeAt(const Eigen::Vector2d& world) const;
  // Direction [rad, map frame, in (-pi/2, pi/2]] of the wall surface nearest to a map-frame point and how
  // clearly there is one direction there (coherence 0..1: 1 along a straight wall, lower at corners and wall
  // ends); false outside the grid or when the grid was built without (MatchingGridOptions::wall_directions).
  // From the structure tensor of the distance field's gradient.
  bool wallDirectionAt(const Eigen::Vector2d& world, double* direction, double* coherence) const;
  // The same where the map is clearest along a map-frame segment (the most coherent of 5 samples from `from` to
  // `to`): a scan line that runs past a junction the world lacks (a removed partition) reads a skewed direction
  // in the junction's corners only. False when no sample lies on the grid.
  bool wallDirectionAlong(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double* direction,
                          double* coherence) const;
  // Hit likelihood in [0, 1] at a map-frame point (nearest cell); 0 outside the grid.
  double likelihoodAt(const Eigen::Vector2d& world) const;

  const Pose2& gridToWorld() const { return grid_to_world_; }
  const Pose2& worldToGrid() const { return world_to_grid_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  double distanceResolution() const { return sd_resolution_; }  // of the signed distance's lattice
  const Eigen::Vector2d& origin() const { return origin_; }
  // Likelihood per cell (row-major, width x height) for branch and bound.
  const std::vector<float>& likelihood() const { return likelihood_; }
  // The grid's box in the map frame (axis-aligned bounds of its corners).
  Eigen::Vector2d worldMin() const { return world_min_; }
  Eigen::Vector2d worldMax() const { return world_max_; }
  bool containsWorld(const Eigen::Vector2d& p) const;
  size_t occupiedCells() const { return occupied_cells_; }

 private:
  int width_, height_;
  double resolution_;
  Eigen::Vector2d origin_;
  Pose2 grid_to_world_, world_to_grid_;
  // Bicubic (Catmull-Rom) interpolation of distance_ at fractional lattice coordinates (cell centres at
  // integers; indices beyond the lattice clamp to its border) and its derivatives per lattice cell.
  double interpolate(double row, double col, double* d_row, double* d_col) const;
  std::vector<double> distance_;   // truncated signed distance per cell of the distance lattice [m]
  double sd_resolution_ = 0.0;     // the distance lattice: the cells split to distance_resolution
  int sd_width_ = 0, sd_height_ = 0;
  std::vector<float> wall_distance_;  // distance to the nearest wall cell [m]
  std::vector<float> beyond_depth_;   // distance of a not-free cell to the free space [m], 0 in free cells
  std::vector<float> likelihood_;
  std::vector<float> wall_direction_;   // grid frame [rad]
  std::vector<float> wall_coherence_;
  Eigen::Vector2d world_min_, world_max_;
  size_t occupied_cells_ = 0;
};

}  // namespace graph_localizer
