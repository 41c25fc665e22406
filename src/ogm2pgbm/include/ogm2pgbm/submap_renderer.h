// Renders the submaps of a PoseGraphMap into one occupancy grid in the map (global) frame, the way
// cartographer_pbstream_to_ros_map does, as a bim_map_server::OccupancyMap.
#pragma once

#include <cstddef>
#include <optional>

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

}  // namespace ogm2pgbm
