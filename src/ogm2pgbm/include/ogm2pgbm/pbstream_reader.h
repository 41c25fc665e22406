// Reads any Cartographer .pbstream (ours or Cartographer's, format version 1 or 2, 2D) into a PoseGraphMap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "ogm2pgbm/pbstream_format.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {

// Limits that keep hostile files from exhausting memory.
struct PbstreamReaderOptions {
  // Largest inflated size of one record. A record is one protobuf message, and protobuf refuses messages
  // of 2 GiB or more anyway; real 2D submaps inflate to a few MB. Inflation stops as soon as this is
  // passed, so a gzip bomb costs at most this much memory. (No ratio cap: deflate's own maximum ratio is
  // about 1032:1, which a legitimate mostly-unknown grid can approach, so a ratio says nothing here.)
  size_t max_inflated_record_bytes = size_t{1} << 30;  // 1 GiB
};

// What a read found beyond the PoseGraphMap: the file's record counts and the cross-references between
// records and the pose graph that the map itself cannot hold. pbstream_validator.h checks it.
struct PbstreamReadInfo {
  std::string path;
  uint64_t file_size = 0;
  size_t num_records = 0;  // including the header
  size_t num_pose_graph_trajectories = 0;
  size_t num_builder_options = 0;  // entries of all_trajectory_builder_options (one per trajectory expected)
  std::vector<std::string> trajectory_sensors;  // per options entry: "RANGE scan, ODOMETRY odom, ..."
  // Skipped records (a frozen load ignores them), by type.
  size_t num_trajectory_data = 0;
  size_t num_imu_data = 0;
  size_t num_odometry_data = 0;
  size_t num_fixed_frame_pose_data = 0;
  size_t num_landmark_data = 0;
  size_t num_unknown_records = 0;  // SerializedData with no field we know (a newer Cartographer)
  // Submap / Node records for which the pose graph lists no global pose (their global_pose is identity).
  std::vector<SubmapId> submaps_without_pose;
  std::vector<NodeId> nodes_without_pose;
  // Pose graph entries without a Submap / Node record.
  size_t num_submap_poses_without_data = 0;
  size_t num_node_poses_without_data = 0;
};

// Parses the file. Global poses of submaps and nodes come from the pose graph; point clouds are
// decoded; submaps and nodes are sorted by (trajectory_id, index); skipped records are counted in
// map.num_skipped_records (and by type in *info). Throws PbstreamError naming the file, the record
// index and byte offset, and the problem, for: a missing file, wrong magic, a size field running past
// the end of the file (truncated, or absurd: never allocated), gzip data that does not inflate or
// inflates past options.max_inflated_record_bytes, a message that does not parse, records out of order
// (header, pose graph, builder options must come first, once each), an unsupported format version, a
// 3D submap, malformed cells or point clouds, and trailing bytes after the last record.
PoseGraphMap readPbstream(const std::string& path, const PbstreamReaderOptions& options = {},
                          PbstreamReadInfo* info = nullptr);

// The same for a pbstream held in a seekable stream (e.g. a std::istringstream of bytes in memory), read
// from its current position to its end; `name` takes the place of the path in messages and info->path.
PoseGraphMap readPbstream(std::istream& in, const std::string& name, const PbstreamReaderOptions& options = {},
                          PbstreamReadInfo* info = nullptr);

}  // namespace ogm2pgbm
