#include "ogm2pgbm/pbstream_writer.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <unistd.h>

#include "ogm2pgbm/parallel.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/point_cloud_compression.h"
#include "pbstream.pb.h"  // generated from proto/pbstream.proto

namespace ogm2pgbm {
namespace {

namespace fs = std::filesystem;
namespace pb = ogm2pgbm::proto;

// What a 2D trajectory without IMU stores; only kept, never used by a frozen load.
constexpr double kGravityConstant = 9.8;

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw PbstreamError("cannot write pbstream '" + path + "': " + problem);
}

void toProto(const Rigid3& t, pb::Rigid3d* out) {
  // Both sub-messages always present; proto3 omits zero fields, so identity is written as w = 1 only.
  pb::Vector3d* tr = out->mutable_translation();
  tr->set_x(t.translation.x());
  tr->set_y(t.translation.y());
  tr->set_z(t.translation.z());
  pb::Quaterniond* q = out->mutable_rotation();
  q->set_x(t.rotation.x());
  q->set_y(t.rotation.y());
  q->set_z(t.rotation.z());
  q->set_w(t.rotation.w());
}

void toProto(const Eigen::Quaterniond& r, pb::Quaterniond* q) {
  q->set_x(r.x());
  q->set_y(r.y());
  q->set_z(r.z());
  q->set_w(r.w());
}

void toProto(const SubmapGrid& g, pb::Grid2D* out) {
  pb::MapLimits* limits = out->mutable_limits();
  limits->set_resolution(g.resolution);
  limits->mutable_max()->set_x(g.max_x);
  limits->mutable_max()->set_y(g.max_y);
  limits->mutable_cell_limits()->set_num_x_cells(g.num_x_cells);
  limits->mutable_cell_limits()->set_num_y_cells(g.num_y_cells);
  out->mutable_cells()->Reserve(static_cast<int>(g.cells.size()));
  for (uint16_t v : g.cells) out->add_cells(v);
  pb::CellBox* box = out->mutable_known_cells_box();
  box->set_max_x(g.known_max_x);
  box->set_max_y(g.known_max_y);
  box->set_min_x(g.known_min_x);
  box->set_min_y(g.known_min_y);
  // Empty, but Cartographer's loader picks the grid type from it: it must be present (tag 4, length 0).
  out->mutable_probability_grid_2d();
  out->set_min_correspondence_cost(g.min_correspondence_cost);
  out->set_max_correspondence_cost(g.max_correspondence_cost);
}

void toProto(const TrajectoryBuilderRecord& r, pb::TrajectoryBuilderOptionsWithSensorIds* out) {
  for (const auto& id : r.sensors) {
    pb::SensorId* sensor = out->add_sensor_id();
    sensor->set_type(static_cast<pb::SensorId::SensorType>(static_cast<int>(id.type)));
    sensor->set_id(id.id);
  }
  pb::TrajectoryBuilderOptions* t = out->mutable_trajectory_builder_options();
  t->set_collate_fixed_frame(r.collate_fixed_frame);
  if (!r.has_2d_options) return;
  // Every option of Cartographer's stock 2D configuration (trajectory_builder_2d.lua), as a real run records
  // it; the record's values where it has them.
  pb::LocalTrajectoryBuilderOptions2D* b = t->mutable_trajectory_builder_2d_options();
  b->set_min_range(r.min_range);
  b->set_max_range(r.max_range);
  b->set_min_z(-0.8f);
  b->set_max_z(2.0f);
  b->set_missing_data_ray_length(r.missing_data_ray_length);
  b->set_num_accumulated_range_data(r.num_accumulated_range_data);
  b->set_voxel_filter_size(r.voxel_filter_size);
  auto voxel = [](pb::AdaptiveVoxelFilterOptions* v, float max_length, float min_num_points, float max_range) {
    v->set_max_length(max_length);
    v->set_min_num_points(min_num_points);
    v->set_max_range(max_range);
  };
  voxel(b->mutable_adaptive_voxel_filter_options(), 0.5f, 200.0f, 50.0f);
  voxel(b->mutable_loop_closure_adaptive_voxel_filter_options(), 0.9f, 100.0f, 50.0f);
  b->set_use_online_correlative_scan_matching(false);
  pb::RealTimeCorrelativeScanMatcherOptions* rt = b->mutable_real_time_correlative_scan_matcher_options();
  rt->set_linear_search_window(0.1);
  rt->set_angular_search_window(20.0 * M_PI / 180.0);
  rt->set_translation_delta_cost_weight(0.1);
  rt->set_rotation_delta_cost_weight(0.1);
  auto solver = [](pb::CeresSolverOptions* o, int iterations) {
    o->set_use_nonmonotonic_steps(false);
    o->set_max_num_iterations(iterations);
    o->set_num_threads(1);
  };
  pb::CeresScanMatcherOptions2D* ceres = b->mutable_ceres_scan_matcher_options();
  ceres->set_occupied_space_weight(1.0);
  ceres->set_translation_weight(10.0);
  ceres->set_rotation_weight(40.0);
  solver(ceres->mutable_ceres_solver_options(), 20);
  pb::MotionFilterOptions* motion = b->mutable_motion_filter_options();
  motion->set_max_time_seconds(r.motion_filter_max_time_seconds);
  motion->set_max_distance_meters(r.motion_filter_max_distance_meters);
  motion->set_max_angle_radians(r.motion_filter_max_angle_radians);
  b->set_imu_gravity_time_constant(10.0);
  pb::PoseExtrapolatorOptions* extrapolator = b->mutable_pose_extrapolator_options();
  extrapolator->set_use_imu_based(false);
  extrapolator->mutable_constant_velocity()->set_imu_gravity_time_constant(10.0);
  extrapolator->mutable_constant_velocity()->set_pose_queue_duration(0.001);
  pb::ImuBasedPoseExtrapolatorOptions* imu = extrapolator->mutable_imu_based();
  imu->set_pose_queue_duration(5.0);
  imu->set_gravity_constant(9.806);
  imu->set_pose_translation_weight(1.0);
  imu->set_pose_rotation_weight(1.0);
  imu->set_imu_acceleration_weight(1.0);
  imu->set_imu_rotation_weight(1.0);
  solver(imu->mutable_solver_options(), 10);
  imu->set_odometry_translation_weight(1.0);
  imu->set_odometry_rotation_weight(1.0);
  pb::SubmapsOptions2D* submaps = b->mutable_submaps_options();
  submaps->set_num_range_data(r.num_range_data);
  submaps->mutable_grid_options_2d()->set_grid_type(pb::GridOptions2D::PROBABILITY_GRID);
  submaps->mutable_grid_options_2d()->set_resolution(r.resolution);
  pb::RangeDataInserterOptions* inserter = submaps->mutable_range_data_inserter_options();
  inserter->set_range_data_inserter_type(pb::RangeDataInserterOptions::PROBABILITY_GRID_INSERTER_2D);
  pb::ProbabilityGridRangeDataInserterOptions2D* p = inserter->mutable_probability_grid_range_data_inserter_options_2d();
  p->set_hit_probability(r.hit_probability);
  p->set_miss_probability(r.miss_probability);
  p->set_insert_free_space(r.insert_free_space);
  pb::TSDFRangeDataInserterOptions2D* tsdf = inserter->mutable_tsdf_range_data_inserter_options_2d();
  tsdf->set_truncation_distance(0.3);
  tsdf->set_maximum_weight(10.0);
  tsdf->set_update_free_space(false);
  tsdf->mutable_normal_estimation_options()->set_num_normal_samples(4);
  tsdf->mutable_normal_estimation_options()->set_sample_radius(0.5f);
  tsdf->set_project_sdf_distance_to_scan_normal(true);
  tsdf->set_update_weight_range_exponent(0);
  tsdf->set_update_weight_angle_scan_normal_to_ray_kernel_bandwidth(0.5);
  tsdf->set_update_weight_distance_cell_to_hit_kernel_bandwidth(0.5);
  b->set_use_imu_data(r.use_imu_data);
}

// gzip (not raw zlib): windowBits 15 + 16 selects the gzip wrapper, as Cartographer's reader expects.
// Level 1 (fastest): grids of large maps are most of the file, and level 1 writes them about four times
// faster than the default level for files only slightly larger; any level decodes the same.
std::string gzip(const std::string& data, const std::string& path) {
  z_stream zs{};
  if (deflateInit2(&zs, Z_BEST_SPEED, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    fail(path, "zlib deflateInit2 failed");
  std::string out(deflateBound(&zs, data.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(&out[0]);
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  const size_t written = zs.total_out;
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) fail(path, "zlib deflate failed (" + std::to_string(rc) + ")");
  out.resize(written);
  return out;
}

// One message serialized and gzip-compressed: a record's payload.
std::string compressRecord(const google::protobuf::Message& message, const char* what, const std::string& path) {
  if (message.ByteSizeLong() > static_cast<size_t>(std::numeric_limits<int>::max()))
    fail(path, std::string(what) + " record exceeds protobuf's 2 GiB message limit");
  std::string serialized;
  if (!message.SerializeToString(&serialized)) fail(path, std::string("cannot serialize the ") + what + " record");
  return gzip(serialized, path);
}

// Serializes, compresses and appends one record (size, then payload) to the stream.
class RecordWriter {
 public:
  RecordWriter(std::ofstream* out, const std::string& path) : out_(out), path_(path) {
    writeU64(kPbstreamMagic);
  }

  void write(const google::protobuf::Message& message, const char* what) {
    writeCompressed(compressRecord(message, what, path_), what);
  }

  // A record compressed beforehand (submaps are compressed in parallel, written in order).
  void writeCompressed(const std::string& compressed, const char* what) {
    writeU64(compressed.size());
    out_->write(compressed.data(), static_cast<std::streamsize>(compressed.size()));
    if (!*out_) fail(path_, std::string("write failed at the ") + what + " record (disk full?)");
  }

 private:
  void writeU64(uint64_t v) {
    char bytes[8];
    for (int i = 0; i < 8; ++i) bytes[i] = static_cast<char>((v >> (8 * i)) & 0xff);  // little-endian
    out_->write(bytes, 8);
  }

  std::ofstream* out_;
  const std::string& path_;
};

void writeRecords(const PoseGraphMap& map, std::ofstream* out, const std::string& path) {
  RecordWriter writer(out, path);

  pb::SerializationHeader header;
  header.set_format_version(kPbstreamFormatVersion);
  writer.write(header, "header");

  // One pose graph trajectory and one builder options entry per trajectory id 0..n-1: Cartographer
  // matches them by position. (validate() has checked that every id in use is below n.)
  const int num_trajectories = map.num_trajectories;

  {
    pb::SerializedData data;
    pb::PoseGraph* graph = data.mutable_pose_graph();
    for (const Constraint& c : map.constraints) {
      pb::Constraint* pc = graph->add_constraint();
      pc->mutable_submap_id()->set_trajectory_id(c.submap_id.trajectory_id);
      pc->mutable_submap_id()->set_submap_index(c.submap_id.submap_index);
      pc->mutable_node_id()->set_trajectory_id(c.node_id.trajectory_id);
      pc->mutable_node_id()->set_node_index(c.node_id.node_index);
      toProto(c.relative_pose, pc->mutable_relative_pose());
      pc->set_tag(c.tag == Constraint::Tag::kInterSubmap ? pb::Constraint::INTER_SUBMAP : pb::Constraint::INTRA_SUBMAP);
      pc->set_translation_weight(c.translation_weight);
      pc->set_rotation_weight(c.rotation_weight);
    }
    for (int t = 0; t < num_trajectories; ++t) {
      pb::Trajectory* traj = graph->add_trajectory();
      traj->set_trajectory_id(t);
      for (const TrajectoryNode& n : map.nodes) {
        if (n.id.trajectory_id != t) continue;
        pb::Trajectory::Node* pn = traj->add_node();
        pn->set_node_index(n.id.node_index);
        pn->set_timestamp(n.timestamp);
        toProto(n.global_pose, pn->mutable_pose());
      }
      for (const Submap& s : map.submaps) {
        if (s.id.trajectory_id != t) continue;
        pb::Trajectory::Submap* ps = traj->add_submap();
        ps->set_submap_index(s.id.submap_index);
        toProto(s.global_pose, ps->mutable_pose());
      }
    }
    writer.write(data, "pose graph");
  }

  {
    pb::SerializedData data;
    pb::AllTrajectoryBuilderOptions* all = data.mutable_all_trajectory_builder_options();
    for (int t = 0; t < num_trajectories; ++t) {
      pb::TrajectoryBuilderOptionsWithSensorIds* o = all->add_options_with_sensor_ids();
      if (static_cast<size_t>(t) < map.builder_options.size()) {
        toProto(map.builder_options[t], o);
        continue;
      }
      pb::SensorId* sensor = o->add_sensor_id();
      sensor->set_type(pb::SensorId::RANGE);
      sensor->set_id("scan");
      o->mutable_trajectory_builder_options();  // present and empty: loads for a frozen map
    }
    writer.write(data, "trajectory builder options");
  }

  // Submap grids are most of a large map's bytes: serialize and compress them on all cores, write in order.
  std::vector<std::string> submap_records(map.submaps.size());
  std::vector<std::string> submap_errors(map.submaps.size());
  parallelFor(map.submaps.size(), 0, [&](size_t k) {
    const Submap& s = map.submaps[k];
    pb::SerializedData data;
    pb::Submap* ps = data.mutable_submap();
    ps->mutable_submap_id()->set_trajectory_id(s.id.trajectory_id);
    ps->mutable_submap_id()->set_submap_index(s.id.submap_index);
    pb::Submap2D* s2 = ps->mutable_submap_2d();
    toProto(s.local_pose, s2->mutable_local_pose());
    s2->set_num_range_data(s.num_range_data);
    s2->set_finished(s.finished);
    toProto(s.grid, s2->mutable_grid());
    try {
      submap_records[k] = compressRecord(data, "submap", path);
    } catch (const std::exception& e) {
      submap_errors[k] = e.what();
    }
  });
  for (size_t k = 0; k < submap_records.size(); ++k) {
    if (!submap_errors[k].empty()) throw PbstreamError(submap_errors[k]);
    writer.writeCompressed(submap_records[k], "submap");
    std::string().swap(submap_records[k]);
  }

  for (const TrajectoryNode& n : map.nodes) {
    pb::SerializedData data;
    pb::Node* pn = data.mutable_node();
    pn->mutable_node_id()->set_trajectory_id(n.id.trajectory_id);
    pn->mutable_node_id()->set_node_index(n.id.node_index);
    pb::TrajectoryNodeData* nd = pn->mutable_node_data();
    nd->set_timestamp(n.timestamp);
    toProto(n.gravity_alignment, nd->mutable_gravity_alignment());
    CompressedPointCloud cloud;
    try {
      cloud = compressPointCloud(n.points);
    } catch (const std::invalid_argument& e) {
      fail(path, "node (" + std::to_string(n.id.trajectory_id) + ", " + std::to_string(n.id.node_index) +
                     "): " + e.what());
    }
    pb::CompressedPointCloud* pc = nd->mutable_filtered_gravity_aligned_point_cloud();
    pc->set_num_points(cloud.num_points);
    pc->mutable_point_data()->Add(cloud.point_data.begin(), cloud.point_data.end());
    toProto(n.local_pose, nd->mutable_local_pose());
    writer.write(data, "node");
  }

  for (int t = 0; t < num_trajectories; ++t) {
    pb::SerializedData data;
    pb::TrajectoryData* td = data.mutable_trajectory_data();
    td->set_trajectory_id(t);
    td->set_gravity_constant(kGravityConstant);
    toProto(Eigen::Quaterniond::Identity(), td->mutable_imu_calibration());
    writer.write(data, "trajectory data");
  }
}

}  // namespace

void writePbstream(const PoseGraphMap& map, const std::string& path) {
  const ValidationReport report = validate(map);
  if (!report.ok()) fail(path, "the map is invalid: " + report.errors.front() +
                                   (report.errors.size() > 1 ? " (and " + std::to_string(report.errors.size() - 1) +
                                                                   " more errors)" : ""));

  // Temporary file in the target's folder, so the final rename is atomic (same file system).
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(path, "cannot create the temporary file '" + tmp + "'");
    writeRecords(map, &out, path);
    out.close();
    if (!out) fail(path, "closing '" + tmp + "' failed (disk full?)");
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) fail(path, "cannot rename '" + tmp + "' into place: " + ec.message());
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
}

}  // namespace ogm2pgbm
