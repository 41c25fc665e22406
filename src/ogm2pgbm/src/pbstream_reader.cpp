#include "ogm2pgbm/pbstream_reader.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <tuple>
#include <utility>

#include "ogm2pgbm/point_cloud_compression.h"
#include "pbstream.pb.h"  // generated from proto/pbstream.proto

namespace ogm2pgbm {
namespace {

namespace fs = std::filesystem;
namespace pb = ogm2pgbm::proto;

// Start of a record's inflation buffer, as a multiple of the compressed size (grown by doubling).
constexpr size_t kInitialInflateRatio = 8;

Rigid3 fromProto(const pb::Rigid3d& p) {
  Rigid3 t;
  t.translation = Eigen::Vector3d(p.translation().x(), p.translation().y(), p.translation().z());
  // Taken as stored (not normalized) so the validator sees what the file holds.
  t.rotation = Eigen::Quaterniond(p.rotation().w(), p.rotation().x(), p.rotation().y(), p.rotation().z());
  return t;
}

Eigen::Quaterniond fromProto(const pb::Quaterniond& q) { return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()); }

std::string idString(int trajectory_id, int index) {
  return "(" + std::to_string(trajectory_id) + ", " + std::to_string(index) + ")";
}

// Reads the records of one file in sequence, owning the framing and the inflation.
class RecordReader {
 public:
  // Reads the file at `path`.
  RecordReader(const std::string& path, const PbstreamReaderOptions& options) : path_(path), options_(options) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) failFile("file not found (expected a Cartographer .pbstream)");
    file_.open(path, std::ios::binary);
    if (!file_) failFile("cannot open the file");
    file_size_ = fs::file_size(path, ec);
    if (ec) failFile("cannot stat the file: " + ec.message());
    in_ = &file_;
    readMagic();
  }

  // Reads `in` from its current position to its end (it must be seekable); `name` stands for the path.
  RecordReader(std::istream& in, const std::string& name, const PbstreamReaderOptions& options)
      : path_(name), options_(options), in_(&in) {
    const std::istream::pos_type start = in.tellg();
    if (start == std::istream::pos_type(-1) || !in.seekg(0, std::ios::end)) failFile("the stream is not seekable");
    const std::istream::pos_type end = in.tellg();
    if (end == std::istream::pos_type(-1) || end < start || !in.seekg(start)) failFile("the stream is not seekable");
    file_size_ = static_cast<uint64_t>(end - start);
    readMagic();
  }

  uint64_t fileSize() const { return file_size_; }
  size_t recordIndex() const { return index_; }
  uint64_t recordOffset() const { return record_offset_; }

  // Reads the next record's inflated payload; false at a clean end of file.
  bool next(std::string* payload) {
    if (offset_ == file_size_) return false;
    index_ = next_index_++;
    record_offset_ = offset_;
    const uint64_t remaining = file_size_ - offset_;
    if (remaining < 8)
      fail(std::to_string(remaining) + " trailing bytes after the last record (too short for a size field)");
    const uint64_t size = readU64();
    offset_ += 8;
    // The size field is untrusted: check it against the file before allocating anything.
    if (size > file_size_ - offset_)
      fail("size field says " + std::to_string(size) + " bytes but only " + std::to_string(file_size_ - offset_) +
           " remain (truncated file, or not a record)");
    if (size > options_.max_inflated_record_bytes)
      fail("size field says " + std::to_string(size) + " bytes, more than the record limit of " +
           std::to_string(options_.max_inflated_record_bytes) + " bytes (max_inflated_record_bytes)");
    std::string compressed(static_cast<size_t>(size), '\0');
    if (size > 0) in_->read(&compressed[0], static_cast<std::streamsize>(size));
    if (!*in_) fail("read error");
    offset_ += size;
    inflate(compressed, payload);
    return true;
  }

  [[noreturn]] void fail(const std::string& problem) const {
    throw PbstreamError("pbstream '" + path_ + "': record " + std::to_string(index_) + " at byte " +
                        std::to_string(record_offset_) + ": " + problem);
  }

  [[noreturn]] void failFile(const std::string& problem) const {
    throw PbstreamError("pbstream '" + path_ + "': " + problem);
  }

 private:
  void readMagic() {
    if (file_size_ < 8) failFile("file is " + std::to_string(file_size_) + " bytes, too short for the 8-byte magic");
    const uint64_t magic = readU64();
    if (magic != kPbstreamMagic)
      failFile("wrong magic number (not a Cartographer .pbstream; expected bytes db 01 f5 5b 7b 1f 1d 7b)");
    offset_ = 8;
  }

  uint64_t readU64() {
    unsigned char b[8];
    in_->read(reinterpret_cast<char*>(b), 8);
    if (!*in_) fail("read error");
    uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | b[i];  // little-endian
    return v;
  }

  void inflate(const std::string& compressed, std::string* out) {
    if (compressed.empty()) fail("empty payload (expected a gzip stream)");
    const size_t cap = options_.max_inflated_record_bytes;
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 16) != Z_OK) fail("zlib inflateInit2 failed");  // gzip wrapper only
    struct Guard {
      z_stream* zs;
      ~Guard() { inflateEnd(zs); }
    } guard{&zs};
    // Grow towards the cap; one byte past the cap tells "too large" from "exactly the cap".
    out->assign(std::min(cap + 1, std::max<size_t>(4096, compressed.size() * kInitialInflateRatio)), '\0');
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
    zs.avail_in = static_cast<uInt>(std::min<size_t>(compressed.size(), std::numeric_limits<uInt>::max()));
    size_t fed = zs.avail_in;
    for (;;) {
      if (zs.total_out == out->size()) {
        if (out->size() > cap)
          fail("inflates to more than " + std::to_string(cap) + " bytes (limit max_inflated_record_bytes; "
               "a gzip bomb?)");
        out->resize(std::min(cap + 1, out->size() * 2));
      }
      zs.next_out = reinterpret_cast<Bytef*>(&(*out)[zs.total_out]);
      zs.avail_out = static_cast<uInt>(std::min<size_t>(out->size() - zs.total_out, std::numeric_limits<uInt>::max()));
      if (zs.avail_in == 0 && fed < compressed.size()) {
        const size_t more = std::min<size_t>(compressed.size() - fed, std::numeric_limits<uInt>::max());
        zs.avail_in = static_cast<uInt>(more);
        fed += more;
      }
      const int rc = ::inflate(&zs, Z_NO_FLUSH);
      if (rc == Z_STREAM_END) break;
      if (rc == Z_OK) continue;
      if (rc == Z_BUF_ERROR && zs.avail_out == 0) continue;  // output full: grow and go on
      if (rc == Z_BUF_ERROR) fail("gzip stream is truncated (no end marker)");
      fail(std::string("gzip data does not inflate: ") + (zs.msg ? zs.msg : ("zlib error " + std::to_string(rc))));
    }
    if (zs.total_out > cap)
      fail("inflates to more than " + std::to_string(cap) + " bytes (limit max_inflated_record_bytes)");
    const size_t unused = zs.avail_in + (compressed.size() - fed);
    if (unused != 0) fail(std::to_string(unused) + " bytes after the end of the gzip stream inside the record");
    out->resize(zs.total_out);
  }

  const std::string path_;
  const PbstreamReaderOptions options_;
  std::ifstream file_;        // when reading a path
  std::istream* in_ = nullptr;  // file_ or the caller's stream
  uint64_t file_size_ = 0;
  uint64_t offset_ = 0;
  uint64_t record_offset_ = 0;
  size_t index_ = 0;       // of the record being read (0 = the header)
  size_t next_index_ = 0;
};

template <typename Message>
void parse(const RecordReader& reader, const std::string& payload, Message* message, const char* what) {
  if (payload.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
      !message->ParseFromArray(payload.data(), static_cast<int>(payload.size())))
    reader.fail(std::string("inflated payload does not parse as ") + what);
}

SubmapGrid gridFromProto(const RecordReader& reader, const std::string& id, const pb::Grid2D& g) {
  SubmapGrid grid;
  grid.resolution = g.limits().resolution();
  grid.max_x = g.limits().max().x();
  grid.max_y = g.limits().max().y();
  grid.num_x_cells = g.limits().cell_limits().num_x_cells();
  grid.num_y_cells = g.limits().cell_limits().num_y_cells();
  grid.cells.resize(static_cast<size_t>(g.cells_size()));
  for (int i = 0; i < g.cells_size(); ++i) {
    const int32_t v = g.cells(i);
    // Values with bit 15 set still fit and are left for the validator; anything else cannot be a cell.
    if (v < 0 || v > std::numeric_limits<uint16_t>::max())
      reader.fail("submap " + id + ": cell " + std::to_string(i) + " holds " + std::to_string(v) +
                  " (expected a 16-bit correspondence-cost value)");
    grid.cells[static_cast<size_t>(i)] = static_cast<uint16_t>(v);
  }
  if (g.has_known_cells_box()) {
    grid.known_max_x = g.known_cells_box().max_x();
    grid.known_max_y = g.known_cells_box().max_y();
    grid.known_min_x = g.known_cells_box().min_x();
    grid.known_min_y = g.known_cells_box().min_y();
  }
  // A grid without these fields (proto3 reads them as 0) gets the standard bounds, which are what the
  // cell values are encoded against.
  const float min_cost = g.min_correspondence_cost(), max_cost = g.max_correspondence_cost();
  grid.min_correspondence_cost = min_cost > 0.f ? min_cost : kMinCorrespondenceCost;
  grid.max_correspondence_cost = max_cost > 0.f ? max_cost : kMaxCorrespondenceCost;
  if (g.has_tsdf_2d()) reader.fail("submap " + id + " holds a TSDF grid (only probability grids are supported)");
  return grid;
}

std::string sensorTypeName(pb::SensorId::SensorType type) {
  switch (type) {
    case pb::SensorId::RANGE: return "RANGE";
    case pb::SensorId::IMU: return "IMU";
    case pb::SensorId::ODOMETRY: return "ODOMETRY";
    case pb::SensorId::FIXED_FRAME_POSE: return "FIXED_FRAME_POSE";
    case pb::SensorId::LANDMARK: return "LANDMARK";
    case pb::SensorId::LOCAL_SLAM_RESULT: return "LOCAL_SLAM_RESULT";
    default: return "TYPE" + std::to_string(static_cast<int>(type));
  }
}

// The options entry of one trajectory: its sensors and what we model of its 2D builder options.
TrajectoryBuilderRecord fromProto(const pb::TrajectoryBuilderOptionsWithSensorIds& o) {
  TrajectoryBuilderRecord r;
  r.sensors.clear();
  for (const auto& s : o.sensor_id())
    r.sensors.push_back({static_cast<TrajectoryBuilderRecord::SensorId::Type>(s.type()), s.id()});
  const pb::TrajectoryBuilderOptions& t = o.trajectory_builder_options();
  r.collate_fixed_frame = t.collate_fixed_frame();
  r.has_2d_options = t.has_trajectory_builder_2d_options();
  if (!r.has_2d_options) return r;
  const pb::LocalTrajectoryBuilderOptions2D& b = t.trajectory_builder_2d_options();
  r.min_range = b.min_range();
  r.max_range = b.max_range();
  r.missing_data_ray_length = b.missing_data_ray_length();
  r.num_accumulated_range_data = b.num_accumulated_range_data();
  r.voxel_filter_size = b.voxel_filter_size();
  r.motion_filter_max_time_seconds = b.motion_filter_options().max_time_seconds();
  r.motion_filter_max_distance_meters = b.motion_filter_options().max_distance_meters();
  r.motion_filter_max_angle_radians = b.motion_filter_options().max_angle_radians();
  r.num_range_data = b.submaps_options().num_range_data();
  r.resolution = b.submaps_options().grid_options_2d().resolution();
  const auto& inserter = b.submaps_options().range_data_inserter_options().probability_grid_range_data_inserter_options_2d();
  r.hit_probability = inserter.hit_probability();
  r.miss_probability = inserter.miss_probability();
  r.insert_free_space = inserter.insert_free_space();
  r.use_imu_data = b.use_imu_data();
  return r;
}

}  // namespace

namespace {

PoseGraphMap readRecords(RecordReader& reader, const std::string& path, PbstreamReadInfo* info_out) {
  PbstreamReadInfo info;
  info.path = path;
  PoseGraphMap map;
  info.file_size = reader.fileSize();

  std::string payload;
  pb::PoseGraph pose_graph;
  bool have_header = false, have_pose_graph = false, have_options = false;

  while (reader.next(&payload)) {
    ++info.num_records;
    if (!have_header) {
      pb::SerializationHeader header;
      parse(reader, payload, &header, "SerializationHeader");
      if (header.format_version() != 1 && header.format_version() != 2)
        reader.fail("unsupported serialization format version " + std::to_string(header.format_version()) +
                    " (expected 1 or 2)");
      map.format_version = header.format_version();
      have_header = true;
      continue;
    }
    pb::SerializedData data;
    parse(reader, payload, &data, "SerializedData");
    payload.clear();
    payload.shrink_to_fit();  // a large record's buffer is not kept around while the next one is read

    if (!have_pose_graph) {
      if (!data.has_pose_graph()) reader.fail("expected the pose graph as the second record");
      pose_graph.Swap(data.mutable_pose_graph());
      have_pose_graph = true;
      continue;
    }
    if (!have_options) {
      if (!data.has_all_trajectory_builder_options())
        reader.fail("expected all_trajectory_builder_options as the third record");
      const pb::AllTrajectoryBuilderOptions& all = data.all_trajectory_builder_options();
      info.num_builder_options = static_cast<size_t>(all.options_with_sensor_ids_size());
      for (const auto& o : all.options_with_sensor_ids()) {
        std::string sensors;
        for (const auto& s : o.sensor_id())
          sensors += (sensors.empty() ? "" : ", ") + sensorTypeName(s.type()) + " " + s.id();
        info.trajectory_sensors.push_back(sensors);
        map.builder_options.push_back(fromProto(o));
      }
      have_options = true;
      continue;
    }

    switch (data.data_case()) {
      case pb::SerializedData::kPoseGraph:
        reader.fail("a second pose graph record (the pose graph must appear once, as the second record)");
      case pb::SerializedData::kAllTrajectoryBuilderOptions:
        reader.fail("a second all_trajectory_builder_options record (it must appear once, as the third record)");
      case pb::SerializedData::kSubmap: {
        const pb::Submap& ps = data.submap();
        Submap s;
        s.id.trajectory_id = ps.submap_id().trajectory_id();
        s.id.submap_index = ps.submap_id().submap_index();
        const std::string id = idString(s.id.trajectory_id, s.id.submap_index);
        if (!ps.has_submap_2d()) reader.fail("submap " + id + " has no submap_2d (3D maps are not supported)");
        const pb::Submap2D& s2 = ps.submap_2d();
        s.local_pose = fromProto(s2.local_pose());
        s.num_range_data = s2.num_range_data();
        s.finished = s2.finished();
        if (!s2.has_grid()) reader.fail("submap " + id + " has no grid");
        s.grid = gridFromProto(reader, id, s2.grid());
        map.submaps.push_back(std::move(s));
        break;
      }
      case pb::SerializedData::kNode: {
        const pb::Node& pn = data.node();
        TrajectoryNode n;
        n.id.trajectory_id = pn.node_id().trajectory_id();
        n.id.node_index = pn.node_id().node_index();
        const pb::TrajectoryNodeData& nd = pn.node_data();
        n.timestamp = nd.timestamp();
        n.local_pose = fromProto(nd.local_pose());
        n.gravity_alignment = nd.has_gravity_alignment() ? fromProto(nd.gravity_alignment())
                                                         : Eigen::Quaterniond::Identity();
        CompressedPointCloud cloud;
        cloud.num_points = nd.filtered_gravity_aligned_point_cloud().num_points();
        const auto& words = nd.filtered_gravity_aligned_point_cloud().point_data();
        cloud.point_data.assign(words.begin(), words.end());
        try {
          n.points = decompressPointCloud(cloud);
        } catch (const std::invalid_argument& e) {
          reader.fail("node " + idString(n.id.trajectory_id, n.id.node_index) + ": point cloud: " + e.what());
        }
        map.nodes.push_back(std::move(n));
        break;
      }
      case pb::SerializedData::kTrajectoryData: ++info.num_trajectory_data; break;
      case pb::SerializedData::kImuData: ++info.num_imu_data; break;
      case pb::SerializedData::kOdometryData: ++info.num_odometry_data; break;
      case pb::SerializedData::kFixedFramePoseData: ++info.num_fixed_frame_pose_data; break;
      case pb::SerializedData::kLandmarkData: ++info.num_landmark_data; break;
      case pb::SerializedData::DATA_NOT_SET: ++info.num_unknown_records; break;
    }
  }
  if (!have_options)
    reader.failFile("file ends after " + std::to_string(info.num_records) +
                    " records; expected at least the header, the pose graph and the trajectory builder options");

  map.num_skipped_records = info.num_trajectory_data + info.num_imu_data + info.num_odometry_data +
                            info.num_fixed_frame_pose_data + info.num_landmark_data + info.num_unknown_records;
  map.num_trajectories = pose_graph.trajectory_size();
  info.num_pose_graph_trajectories = static_cast<size_t>(pose_graph.trajectory_size());

  for (const pb::Constraint& pc : pose_graph.constraint()) {
    Constraint c;
    c.submap_id.trajectory_id = pc.submap_id().trajectory_id();
    c.submap_id.submap_index = pc.submap_id().submap_index();
    c.node_id.trajectory_id = pc.node_id().trajectory_id();
    c.node_id.node_index = pc.node_id().node_index();
    c.relative_pose = fromProto(pc.relative_pose());
    c.tag = pc.tag() == pb::Constraint::INTER_SUBMAP ? Constraint::Tag::kInterSubmap : Constraint::Tag::kIntraSubmap;
    c.translation_weight = pc.translation_weight();
    c.rotation_weight = pc.rotation_weight();
    map.constraints.push_back(c);
  }

  // Global poses from the pose graph, keyed by (trajectory_id, index).
  std::map<std::pair<int, int>, Rigid3> submap_poses, node_poses;
  for (const pb::Trajectory& t : pose_graph.trajectory()) {
    for (const auto& s : t.submap()) submap_poses[{t.trajectory_id(), s.submap_index()}] = fromProto(s.pose());
    for (const auto& n : t.node()) node_poses[{t.trajectory_id(), n.node_index()}] = fromProto(n.pose());
  }
  size_t submaps_with_pose = 0, nodes_with_pose = 0;
  for (Submap& s : map.submaps) {
    const auto it = submap_poses.find({s.id.trajectory_id, s.id.submap_index});
    if (it == submap_poses.end()) {
      info.submaps_without_pose.push_back(s.id);
    } else {
      s.global_pose = it->second;
      ++submaps_with_pose;
    }
  }
  for (TrajectoryNode& n : map.nodes) {
    const auto it = node_poses.find({n.id.trajectory_id, n.id.node_index});
    if (it == node_poses.end()) {
      info.nodes_without_pose.push_back(n.id);
    } else {
      n.global_pose = it->second;
      ++nodes_with_pose;
    }
  }
  // Duplicated records would make these negative; the validator reports duplicates on its own.
  const auto without = [](size_t poses, size_t matched) { return poses > matched ? poses - matched : 0; };
  info.num_submap_poses_without_data = without(submap_poses.size(), submaps_with_pose);
  info.num_node_poses_without_data = without(node_poses.size(), nodes_with_pose);

  std::stable_sort(map.submaps.begin(), map.submaps.end(), [](const Submap& a, const Submap& b) {
    return std::tie(a.id.trajectory_id, a.id.submap_index) < std::tie(b.id.trajectory_id, b.id.submap_index);
  });
  std::stable_sort(map.nodes.begin(), map.nodes.end(), [](const TrajectoryNode& a, const TrajectoryNode& b) {
    return std::tie(a.id.trajectory_id, a.id.node_index) < std::tie(b.id.trajectory_id, b.id.node_index);
  });

  if (info_out) *info_out = std::move(info);
  return map;
}

}  // namespace

PoseGraphMap readPbstream(const std::string& path, const PbstreamReaderOptions& options, PbstreamReadInfo* info) {
  RecordReader reader(path, options);
  return readRecords(reader, path, info);
}

PoseGraphMap readPbstream(std::istream& in, const std::string& name, const PbstreamReaderOptions& options,
                          PbstreamReadInfo* info) {
  RecordReader reader(in, name, options);
  return readRecords(reader, name, info);
}

}  // namespace ogm2pgbm
