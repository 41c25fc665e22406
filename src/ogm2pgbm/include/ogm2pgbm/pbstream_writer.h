// Writes a PoseGraphMap as a Cartographer .pbstream (serialization format version 2).
#pragma once

#include <string>

#include "ogm2pgbm/pbstream_format.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {

// Writes, in Cartographer's order: header (version 2), pose graph (one trajectory per trajectory id with
// the node and submap global poses; the constraints), all_trajectory_builder_options (one entry per
// trajectory, a RANGE sensor "scan"), the submaps (probability grids), the nodes (compressed point clouds)
// and one trajectory_data record per trajectory. Every message is gzip-compressed on its own and preceded
// by its little-endian uint64 size. The map is validated first (pbstream_validator.h): a map with
// validation errors is refused. The file is written to a temporary file in the same folder and renamed
// into place; on any failure nothing is left behind and PbstreamError names the file and the problem.
void writePbstream(const PoseGraphMap& map, const std::string& path);

}  // namespace ogm2pgbm
