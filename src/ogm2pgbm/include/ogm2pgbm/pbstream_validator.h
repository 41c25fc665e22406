// Checks that a PoseGraphMap is one Cartographer can load as a frozen 2D map.
#pragma once

#include <string>
#include <vector>

#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {

// Problems found, as human-readable lines. Errors make the map unusable (or unwritable); warnings are
// worth knowing but normal (real Cartographer files end with an unfinished submap).
struct ValidationReport {
  std::vector<std::string> errors;
  std::vector<std::string> warnings;

  bool ok() const { return errors.empty(); }
  std::string toString() const;  // one "error: ..." / "warning: ..." line each, or "no problems found"
};

// Tolerances of the checks.
struct ValidationOptions {
  double quaternion_norm_tolerance = 1e-6;  // | |q| - 1 | allowed (Cartographer stores normalized doubles)
  size_t max_ids_listed = 5;                // offending ids named per problem before "..."
};

// Checks: format version 1 or 2; unique submap and node ids with trajectory ids in 0..num_trajectories-1;
// every constraint refers to an existing submap and node; grids decodable (resolution > 0, cells ==
// num_x_cells * num_y_cells, no value with bit 15 set, known box inside the grid, finite limits);
// finite poses and unit quaternions (node and submap poses, constraints, gravity alignment); nodes
// covered by an INTRA_SUBMAP constraint and increasing timestamps (warnings); unfinished submaps
// (warning). With `info` from readPbstream it also checks what only the file shows: every Submap and
// Node record has a pose in the pose graph, one builder-options entry per trajectory, and every pose
// graph entry has its record (a file cut at a record boundary passes the reader: the framing has no
// trailer, so this is where such a truncation shows).
ValidationReport validate(const PoseGraphMap& map, const PbstreamReadInfo* info = nullptr,
                          const ValidationOptions& options = {});

}  // namespace ogm2pgbm
