// Renders the submaps of a PoseGraphMap into one occupancy grid in the map (global) frame, the way
// cartographer_pbstream_to_ros_map does, as a bim_map_server::OccupancyMap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {

// Placement of the output grid, given explicitly (e.g. an input OGM's, to compare cell for cell).
struct RenderFrame {
  double resolution = 0.05;  // m per cell
  double origin_x = 0.0;     // pose of the lower-left corner of cell (0, 0) in the output frame [m, m, rad]
  double origin_y = 0.0;
  double origin_yaw = 0.0;
  int width = 0;   // cells along x
  int height = 0;  // cells along y

  static RenderFrame of(const bim_map_server::OccupancyMap& map) {
    return {map.resolution, map.origin_x, map.origin_y, map.origin_yaw, map.width, map.height};
  }
};

// How the evidence of overlapping submaps becomes one grid.
enum class SubmapPainting {
  // Ours: log-odds summed over the submaps, classified by free_threshold / occupied_threshold (trinary output).
  kLogOdds,
  // Cartographer's (cartographer_pbstream_to_ros_map, cartographer_occupancy_grid_node): every cell starts grey
  // (128); each submap in id order paints delta = 128 - L(p), with L(p) the log-odds integer 1..255 of its
  // probability (p 0.1 -> 1, 0.5 -> 128, 0.9 -> 255), through premultiplied alpha: a free cell adds delta (white
  // as p -> 0.1), an occupied one darkens by |delta| / 255 (one submap at p 0.9 paints 64, black only after
  // several). The output is graded as cartographer_occupancy_grid_node publishes it: round((1 - grey/255) x 100),
  // -1 where no submap knows the cell. Nearest-cell sampling, or bilinear (`interpolate`) as cairo where the output
  // resolution differs from a submap's. cartographer_pbstream_to_ros_map paints unfinished submaps too: set
  // include_unfinished to reproduce it.
  kCartographer,
};

struct SubmapRenderOptions {
  // Output m per cell; 0 = the finest resolution of the rendered submaps. Ignored when `frame` is set.
  double resolution = 0.0;
  // Unfinished submaps are still being built (a real file ends with one); they are left out by default,
  // as a frozen Cartographer map never matches against them.
  bool include_unfinished = false;
  // Thresholds on the combined occupancy probability: below free_threshold free, above
  // occupied_threshold occupied, else (and where no submap observed the cell) unknown. Symmetric about
  // 0.5, so a cell on which two submaps disagree equally stays unknown.
  double free_threshold = 0.35;
  double occupied_threshold = 0.65;
  // Output grid placement; unset = the bounding box of the submaps' known cells, origin snapped to a
  // multiple of the resolution, yaw 0.
  std::optional<RenderFrame> frame;
  // Transform from the pose graph's map frame to the output frame (identity: render in the map frame).
  Rigid3 output_from_map;
  SubmapPainting painting = SubmapPainting::kLogOdds;
  // kCartographer only: sample each submap bilinearly in premultiplied (value, alpha) between the four cells around
  // an output cell centre, as cairo's default filter does where the output's cells are not the submap's (another
  // resolution, or placement); false: the nearest cell. One-cell wall faces then grey where they are resampled.
  bool interpolate = false;
  // Refuse outputs larger than this (a hostile or broken file must not allocate gigabytes).
  size_t max_cells = 100000000;
};

// Submap grids live in the trajectory's local frame; a submap's grid point q lands in the map frame at
// global_pose * local_pose^-1 * q (both poses are those of the submap's origin). Each output cell centre
// is mapped back into each submap's grid (so rotated submaps are handled exactly); when the output is
// coarser than a submap, k x k samples per cell are taken and the most occupied one is that submap's
// evidence, so thin walls survive downsampling. Evidence of overlapping submaps is combined by summing
// log-odds (each submap's p is clamped to Cartographer's [0.1, 0.9]), i.e. treated as independent
// observations: agreeing submaps reinforce, disagreeing ones cancel towards unknown. (Consecutive
// submaps share scans, so the sum overcounts, but uniformly: the sign and thus the class rarely change.)
// Throws std::invalid_argument for a submap whose grid is malformed (validate first) or an output over
// max_cells.
bim_map_server::OccupancyMap renderSubmaps(const PoseGraphMap& map, const SubmapRenderOptions& options = {});

// Cartographer's painting (SubmapPainting::kCartographer) as the grey levels it writes into its PGM: 128 where no
// submap knows a cell, 255 white. map_server reads p = (255 - grey) / 255 (occupied_thresh 0.65, free_thresh 0.196
// in the yaml cartographer_pbstream_to_ros_map writes). `painting` in the options is ignored.
struct CartographerPainting {
  RenderFrame frame;
  std::vector<uint8_t> grey;      // row-major from the frame's origin, index y * width + x
  std::vector<uint8_t> observed;  // 1 where a submap knows the cell
  double occupancy(size_t i) const { return (255.0 - grey[i]) / 255.0; }
};
CartographerPainting paintLikeCartographer(const PoseGraphMap& map, const SubmapRenderOptions& options = {});

// How Cartographer's painter shows a pose-graph map against the building's OGM, cell for cell in the OGM's grid
// (options.frame is set to it, or to options.resolution over the same area, each OGM cell then reading the painted
// cell under its centre; output_from_map places the pose graph's frame in the OGM's): of the OGM's wall faces
// a scan can see (occupied cells with a 4-neighbour in the building's free space, FreeSpaceMask), the share
// painted occupied (p >= occupied_threshold, the 0.65 of the yaml cartographer_pbstream_to_ros_map writes), and of
// the free cells inside the building the share painted free (p <= free_threshold, its 0.196).
struct CartographerRenderCheck {
  size_t wall_faces = 0, wall_faces_occupied = 0;
  size_t free_cells = 0, free_cells_free = 0;
  double wallFacesOccupied() const { return wall_faces ? static_cast<double>(wall_faces_occupied) / wall_faces : 0.0; }
  double freeCellsFree() const { return free_cells ? static_cast<double>(free_cells_free) / free_cells : 0.0; }
};
CartographerRenderCheck checkCartographerRendering(const PoseGraphMap& map, const bim_map_server::OccupancyMap& ogm,
                                                   SubmapRenderOptions options = {},
                                                   double occupied_threshold = 0.65, double free_threshold = 0.196);

// Cartographer's log-odds integer of a probability (ProbabilityToLogOddsInteger): 1 at p 0.1, 128 at 0.5, 255 at
// 0.9, p clamped to [0.1, 0.9].
int cartographerLogOddsInteger(double probability);

}  // namespace ogm2pgbm
