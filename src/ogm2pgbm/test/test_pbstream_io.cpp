// Pins the .pbstream encoding our writer produces (read back independently of our reader), the
// write -> read round trip, and reading a file written by real Cartographer.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numeric>
#include <sstream>

#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/pbstream_writer.h"
#include "ogm2pgbm/point_cloud_compression.h"
#include "pbstream_test_util.h"

namespace ogm2pgbm {
namespace {

using namespace ogm2pgbm::testing;
namespace fs = std::filesystem;

const std::string kCartographerFile = std::string(SHARED_DATA_DIR) + "/pbstream/ogm2pgbm_empty_office.pbstream";

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The inflated payloads of a written file, in order.
std::vector<std::string> writtenPayloads(const std::string& path) {
  const RawFile raw = splitRecords(readFile(path));
  std::vector<std::string> out;
  for (const RawRecord& r : raw.records) out.push_back(gunzipBytes(r.compressed));
  return out;
}

// --- encoding facts -----------------------------------------------------------------------------

TEST(GridEncoding, MapsProbabilitiesToCartographerCellValues) {
  EXPECT_EQ(correspondenceCostToValue(1.f - 0.9f), 1);      // occupied (p 0.9)
  EXPECT_EQ(correspondenceCostToValue(1.f - 0.1f), 32767);  // free (p 0.1)
  EXPECT_EQ(correspondenceCostToValue(0.5f), 16384);
  EXPECT_EQ(correspondenceCostToValue(0.0f), 1);      // clamped to 0.1
  EXPECT_EQ(correspondenceCostToValue(1.0f), 32767);  // clamped to 0.9
  EXPECT_EQ(kUnknownCell, 0);
  EXPECT_FLOAT_EQ(valueToCorrespondenceCost(1), 0.1f);
  EXPECT_FLOAT_EQ(valueToCorrespondenceCost(32767), 0.9f);
  EXPECT_FLOAT_EQ(valueToCorrespondenceCost(0), kMaxCorrespondenceCost);
  EXPECT_FLOAT_EQ(valueToCorrespondenceCost(1 | kUpdateMarker), 0.1f);  // the marker is not part of the value
  for (int v = 1; v <= 32767; v += 97) EXPECT_EQ(correspondenceCostToValue(valueToCorrespondenceCost(v)), v);
}

TEST(GridEncoding, IndexesCellsFromMaxWithNumXSpanningLocalY) {
  SubmapGrid g;
  g.resolution = 0.5;
  g.max_x = 2.0;
  g.max_y = 1.0;
  g.num_x_cells = 4;  // along -y
  g.num_y_cells = 3;  // along -x
  g.cells.resize(12);
  std::iota(g.cells.begin(), g.cells.end(), 1);
  EXPECT_EQ(g.cellCenter(0, 0), Eigen::Vector2d(1.75, 0.75));
  EXPECT_EQ(g.cellCenter(1, 0), Eigen::Vector2d(1.75, 0.25));   // x_idx grows towards -y
  EXPECT_EQ(g.cellCenter(0, 1), Eigen::Vector2d(1.25, 0.75));   // y_idx grows towards -x
  EXPECT_EQ(g.cellCenter(3, 2), Eigen::Vector2d(0.75, -0.75));
  EXPECT_EQ(g.value(1, 2), 4 * 2 + 1 + 1);  // flat index num_x_cells * y_idx + x_idx
  int x = -1, y = -1;
  ASSERT_TRUE(g.cellIndex({1.3, -0.2}, &x, &y));
  EXPECT_EQ(x, 2);
  EXPECT_EQ(y, 1);
  EXPECT_FALSE(g.cellIndex({2.01, 0.0}, &x, &y));  // beyond max
  EXPECT_FALSE(g.cellIndex({0.0, -1.01}, &x, &y));
  EXPECT_FALSE(g.cellIndex({std::nan(""), 0.0}, &x, &y));
  g.cells[0] = kUnknownCell;
  EXPECT_LT(g.probability(0, 0), 0.0);
  g.cells[1] = correspondenceCostToValue(0.1f);
  EXPECT_NEAR(g.probability(1, 0), 0.9, 1e-6);
}

TEST(Timestamps, ConvertsUnixEpochToUniversalTicks) {
  EXPECT_EQ(toUniversalTicks(0.0), 621355968000000000LL);
  EXPECT_EQ(toUniversalTicks(1.5), 621355968000000000LL + 15000000LL);
  EXPECT_EQ(toUniversalTicks(1700000000.1234567), 621355968000000000LL + 17000000001234567LL);
  EXPECT_DOUBLE_EQ(fromUniversalTicks(621355968000000000LL), 0.0);
  EXPECT_NEAR(fromUniversalTicks(toUniversalTicks(1700000000.25)), 1700000000.25, 1e-7);
  EXPECT_NEAR(fromUniversalTicks(toUniversalTicks(-2.5)), -2.5, 1e-7);
}

TEST(Rigid3, ComposesAndInverts2DPoses) {
  const Rigid3 a = Rigid3::from2D(1.0, 2.0, M_PI / 2);
  const Rigid3 b = Rigid3::from2D(0.5, 0.0, 0.25);
  EXPECT_NEAR(a.yaw(), M_PI / 2, 1e-12);
  const Eigen::Vector3d p = a * Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_NEAR(p.x(), 1.0, 1e-12);
  EXPECT_NEAR(p.y(), 3.0, 1e-12);
  const Rigid3 ab = a * b;
  EXPECT_NEAR(ab.yaw(), M_PI / 2 + 0.25, 1e-12);
  EXPECT_NEAR(ab.translation.x(), 1.0, 1e-12);
  EXPECT_NEAR(ab.translation.y(), 2.5, 1e-12);
  const Rigid3 id = ab * ab.inverse();
  EXPECT_NEAR(id.translation.norm(), 0.0, 1e-12);
  EXPECT_NEAR(id.rotation.w(), 1.0, 1e-12);
}

// --- what the writer puts on disk ------------------------------------------------------------------

TEST(PbstreamWriter, WritesMagicRecordsInCartographerOrderAndEndsExactlyAfterTheLast) {
  const std::string path = scratchDir() + "/order.pbstream";
  const PoseGraphMap map = smallMap();
  writePbstream(map, path);
  const std::string bytes = readFile(path);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\xdb\x01\xf5\x5b\x7b\x1f\x1d\x7b", 8));
  const RawFile raw = splitRecords(bytes);
  EXPECT_EQ(raw.consumed, raw.size) << "the stream must end exactly after the last record";
  // header, pose graph, options, 2 submaps, 3 nodes, 1 trajectory data
  ASSERT_EQ(raw.records.size(), 9u);
  for (const RawRecord& r : raw.records) {
    ASSERT_GE(r.compressed.size(), 2u);
    EXPECT_EQ(static_cast<unsigned char>(r.compressed[0]), 0x1f);  // each record is its own gzip stream
    EXPECT_EQ(static_cast<unsigned char>(r.compressed[1]), 0x8b);
  }
  const std::vector<std::string> p = writtenPayloads(path);
  EXPECT_EQ(field(p[0], 1).varint, 2u);  // SerializationHeader.format_version
  const int expected_type[] = {0, 1, 2, 3, 3, 4, 4, 4, 5};
  for (size_t i = 1; i < p.size(); ++i) {
    const std::vector<WireField> f = wireFields(p[i]);
    ASSERT_EQ(f.size(), 1u) << "record " << i << ": SerializedData holds one oneof field";
    EXPECT_EQ(f[0].number, expected_type[i]) << "record " << i;
  }
}

TEST(PbstreamWriter, WritesIdentityQuaternionsWithWOne) {
  const std::string path = scratchDir() + "/quat.pbstream";
  writePbstream(smallMap(), path);
  const std::vector<std::string> p = writtenPayloads(path);
  // PoseGraph.trajectory[0].node[0].pose (node 0 is at the identity)
  const std::string graph = field(p[1], 1).bytes;
  const std::string trajectory = field(graph, 4).bytes;
  const std::string node0 = field(trajectory, 1).bytes;
  const std::string pose = field(node0, 5).bytes;
  EXPECT_TRUE(hasField(pose, 1)) << "translation present";
  const std::string rotation = field(pose, 2).bytes;
  // Exactly one field: w (4), fixed64, 1.0 -- x, y, z are zero and omitted by proto3.
  EXPECT_EQ(rotation, std::string("\x21\x00\x00\x00\x00\x00\x00\xf0\x3f", 9));
  // The node record's gravity alignment and the trajectory data's imu calibration too.
  const std::string node_data = field(field(p[5], 4).bytes, 5).bytes;
  EXPECT_EQ(field(node_data, 2).bytes, std::string("\x21\x00\x00\x00\x00\x00\x00\xf0\x3f", 9));
  const std::string trajectory_data = field(p[8], 5).bytes;
  EXPECT_EQ(field(trajectory_data, 3).bytes, std::string("\x21\x00\x00\x00\x00\x00\x00\xf0\x3f", 9));
  EXPECT_DOUBLE_EQ(asDouble(field(trajectory_data, 2)), 9.8);
}

TEST(PbstreamWriter, WritesProbabilityGrid2DPresentAndCellsAsCostValues) {
  const std::string path = scratchDir() + "/grid.pbstream";
  const PoseGraphMap map = smallMap();
  writePbstream(map, path);
  const std::vector<std::string> p = writtenPayloads(path);
  const std::string submap = field(p[3], 3).bytes;
  const std::string submap_id = field(submap, 1).bytes;
  EXPECT_FALSE(hasField(submap_id, 2)) << "submap_index 0 omitted";
  const std::string submap_2d = field(submap, 2).bytes;
  EXPECT_EQ(field(submap_2d, 2).varint, 180u);  // num_range_data
  EXPECT_EQ(field(submap_2d, 3).varint, 1u);    // finished
  const std::string grid = field(submap_2d, 4).bytes;
  // probability_grid_2d: tag (4 << 3 | 2) = 0x22, length 0.
  const WireField pg = field(grid, 4);
  EXPECT_EQ(pg.wire_type, 2);
  EXPECT_TRUE(pg.bytes.empty());
  EXPECT_NE(grid.find(std::string("\x22\x00", 2)), std::string::npos);
  EXPECT_FLOAT_EQ(asFloat(field(grid, 6)), 0.1f);  // min_correspondence_cost
  EXPECT_FLOAT_EQ(asFloat(field(grid, 7)), 0.9f);  // max_correspondence_cost
  // Cells: packed varints, p 0.1 (free) = 32767, p 0.9 (occupied) = 1, unknown = 0.
  const std::vector<int64_t> cells = packedVarints(field(grid, 2).bytes);
  ASSERT_EQ(cells.size(), 36u);
  EXPECT_EQ(cells[0], 32767);
  EXPECT_EQ(cells[3], 1);
  EXPECT_EQ(cells[7], 0);
  // MapLimits: resolution, max, cell limits.
  const std::string limits = field(grid, 1).bytes;
  EXPECT_DOUBLE_EQ(asDouble(field(limits, 1)), 0.05);
  EXPECT_DOUBLE_EQ(asDouble(field(field(limits, 2).bytes, 1)), 0.15);
  EXPECT_EQ(field(field(limits, 3).bytes, 1).varint, 6u);
  // Known cells box: max_x (1), max_y (2) = 5; min_x, min_y = 0 omitted.
  const std::string box = field(grid, 3).bytes;
  EXPECT_EQ(field(box, 1).varint, 5u);
  EXPECT_EQ(field(box, 2).varint, 5u);
}

TEST(PbstreamWriter, WritesNodeTimestampAndCompressedPoints) {
  PoseGraphMap map = smallMap();
  map.nodes[0].timestamp = toUniversalTicks(0.0);
  map.nodes[0].points = {{1.025f, -0.001f, 0.f}};
  const std::string path = scratchDir() + "/node.pbstream";
  writePbstream(map, path);
  const std::vector<std::string> p = writtenPayloads(path);
  const std::string node = field(p[5], 4).bytes;
  const std::string node_data = field(node, 5).bytes;
  EXPECT_EQ(field(node_data, 1).varint, 621355968000000000ULL);
  const std::string cloud = field(node_data, 3).bytes;
  EXPECT_EQ(field(cloud, 1).varint, 1u);
  // [count 1, block (1, -1, 0)], then ((0 << 10 | 1023) << 10) | 1. Negative int32 varints use 10 bytes.
  const std::vector<int64_t> words = packedVarints(field(cloud, 3).bytes);
  ASSERT_EQ(words.size(), 5u);
  EXPECT_EQ(words[0], 1);
  EXPECT_EQ(words[1], 1);
  EXPECT_EQ(static_cast<int32_t>(words[2]), -1);
  EXPECT_EQ(words[3], 0);
  EXPECT_EQ(words[4], (1023 << 10) | 1);
  EXPECT_TRUE(hasField(node_data, 7)) << "local_pose";
}

// --- round trips ------------------------------------------------------------------------------------

void expectPoseNear(const Rigid3& a, const Rigid3& b, const std::string& what) {
  EXPECT_NEAR((a.translation - b.translation).norm(), 0.0, 1e-12) << what;
  EXPECT_NEAR(a.rotation.angularDistance(b.rotation), 0.0, 1e-9) << what;
}

void expectMapsEqual(const PoseGraphMap& a, const PoseGraphMap& b) {
  EXPECT_EQ(a.num_trajectories, b.num_trajectories);
  ASSERT_EQ(a.submaps.size(), b.submaps.size());
  for (size_t i = 0; i < a.submaps.size(); ++i) {
    const Submap& x = a.submaps[i];
    const Submap& y = b.submaps[i];
    EXPECT_TRUE(x.id == y.id);
    expectPoseNear(x.local_pose, y.local_pose, "submap local pose");
    expectPoseNear(x.global_pose, y.global_pose, "submap global pose");
    EXPECT_EQ(x.num_range_data, y.num_range_data);
    EXPECT_EQ(x.finished, y.finished);
    EXPECT_DOUBLE_EQ(x.grid.resolution, y.grid.resolution);
    EXPECT_DOUBLE_EQ(x.grid.max_x, y.grid.max_x);
    EXPECT_DOUBLE_EQ(x.grid.max_y, y.grid.max_y);
    EXPECT_EQ(x.grid.num_x_cells, y.grid.num_x_cells);
    EXPECT_EQ(x.grid.num_y_cells, y.grid.num_y_cells);
    EXPECT_EQ(x.grid.cells, y.grid.cells);
    EXPECT_EQ(x.grid.known_min_x, y.grid.known_min_x);
    EXPECT_EQ(x.grid.known_max_x, y.grid.known_max_x);
    EXPECT_EQ(x.grid.known_min_y, y.grid.known_min_y);
    EXPECT_EQ(x.grid.known_max_y, y.grid.known_max_y);
  }
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (size_t i = 0; i < a.nodes.size(); ++i) {
    const TrajectoryNode& x = a.nodes[i];
    const TrajectoryNode& y = b.nodes[i];
    EXPECT_TRUE(x.id == y.id);
    EXPECT_EQ(x.timestamp, y.timestamp);
    expectPoseNear(x.local_pose, y.local_pose, "node local pose");
    expectPoseNear(x.global_pose, y.global_pose, "node global pose");
    ASSERT_EQ(x.points.size(), y.points.size());
    for (size_t k = 0; k < x.points.size(); ++k)
      ASSERT_LE((x.points[k] - y.points[k]).cwiseAbs().maxCoeff(), 0.0005f + 1e-5f) << "node " << i << " point " << k;
  }
  ASSERT_EQ(a.constraints.size(), b.constraints.size());
  for (size_t i = 0; i < a.constraints.size(); ++i) {
    const Constraint& x = a.constraints[i];
    const Constraint& y = b.constraints[i];
    EXPECT_TRUE(x.submap_id == y.submap_id);
    EXPECT_TRUE(x.node_id == y.node_id);
    EXPECT_EQ(x.tag, y.tag);
    expectPoseNear(x.relative_pose, y.relative_pose, "constraint");
    EXPECT_DOUBLE_EQ(x.translation_weight, y.translation_weight);
    EXPECT_DOUBLE_EQ(x.rotation_weight, y.rotation_weight);
  }
}

TEST(PbstreamRoundTrip, ReadsBackWhatItWrote) {
  const PoseGraphMap map = smallMap();
  const std::string path = scratchDir() + "/roundtrip.pbstream";
  writePbstream(map, path);
  PbstreamReadInfo info;
  const PoseGraphMap back = readPbstream(path, {}, &info);
  EXPECT_EQ(back.format_version, 2u);
  expectMapsEqual(map, back);
  EXPECT_EQ(back.num_skipped_records, 1u);  // the trajectory data record
  EXPECT_EQ(info.num_trajectory_data, 1u);
  EXPECT_EQ(info.num_builder_options, 1u);
  ASSERT_EQ(info.trajectory_sensors.size(), 1u);
  EXPECT_EQ(info.trajectory_sensors[0], "RANGE scan");
  EXPECT_TRUE(validate(back, &info).ok()) << validate(back, &info).toString();
}

TEST(PbstreamReader, ReadsTheBuilderOptionsARealRunRecorded) {
  const PoseGraphMap map = readPbstream(kCartographerFile);
  ASSERT_EQ(map.builder_options.size(), 1u);
  const TrajectoryBuilderRecord& b = map.builder_options[0];
  ASSERT_EQ(b.sensors.size(), 2u);
  EXPECT_EQ(b.sensors[0].type, TrajectoryBuilderRecord::SensorId::Type::kRange);
  EXPECT_EQ(b.sensors[0].id, "scan");
  EXPECT_EQ(b.sensors[1].type, TrajectoryBuilderRecord::SensorId::Type::kOdometry);
  EXPECT_EQ(b.sensors[1].id, "odom");
  EXPECT_TRUE(b.has_2d_options);
  EXPECT_EQ(b.num_range_data, 90);
  EXPECT_FLOAT_EQ(b.resolution, 0.05f);
  EXPECT_DOUBLE_EQ(b.hit_probability, 0.55);
  EXPECT_DOUBLE_EQ(b.miss_probability, 0.49);
  EXPECT_TRUE(b.insert_free_space);
  EXPECT_DOUBLE_EQ(b.motion_filter_max_distance_meters, 0.2);
  EXPECT_NEAR(b.motion_filter_max_angle_radians, M_PI / 180.0, 1e-12);
  EXPECT_DOUBLE_EQ(b.motion_filter_max_time_seconds, 5.0);
  EXPECT_FLOAT_EQ(b.max_range, 30.0f);
  EXPECT_EQ(b.num_accumulated_range_data, 1);
  EXPECT_TRUE(b.collate_fixed_frame);
}

TEST(PbstreamRoundTrip, WritesTheBuilderOptionsAsARealRunRecordsThem) {
  PoseGraphMap map = smallMap();
  TrajectoryBuilderRecord record;
  record.sensors.push_back({TrajectoryBuilderRecord::SensorId::Type::kOdometry, "odom"});
  record.max_range = 15.0f;
  record.resolution = 0.035323f;
  record.num_range_data = 45;
  map.builder_options = {record};
  const std::string path = scratchDir() + "/with_options.pbstream";
  writePbstream(map, path);
  PbstreamReadInfo info;
  const PoseGraphMap back = readPbstream(path, {}, &info);
  EXPECT_EQ(info.trajectory_sensors[0], "RANGE scan, ODOMETRY odom");
  ASSERT_EQ(back.builder_options.size(), 1u);
  const TrajectoryBuilderRecord& b = back.builder_options[0];
  EXPECT_TRUE(b.has_2d_options);
  EXPECT_FLOAT_EQ(b.max_range, 15.0f);
  EXPECT_FLOAT_EQ(b.resolution, 0.035323f);
  EXPECT_EQ(b.num_range_data, 45);
  EXPECT_DOUBLE_EQ(b.motion_filter_max_distance_meters, 0.2);
  EXPECT_DOUBLE_EQ(b.hit_probability, 0.55);
  // The options record carries the stock configuration around these values: about the size of a real run's
  // (763 bytes with its 3D options, which a 2D run never reads and we leave out).
  const std::vector<std::string> payloads = writtenPayloads(path);
  EXPECT_GT(payloads[2].size(), 300u);
  // Without a record: an empty options message, as before (it loads as well).
  map.builder_options.clear();
  writePbstream(map, path);
  EXPECT_FALSE(readPbstream(path).builder_options.at(0).has_2d_options);
  EXPECT_LT(writtenPayloads(path)[2].size(), 20u);
}

TEST(PbstreamReader, ReadsBytesInMemoryLikeTheFile) {
  const PoseGraphMap map = smallMap();
  const std::string path = scratchDir() + "/in_memory.pbstream";
  writePbstream(map, path);
  // Read from a position other than 0: the stream is read from where it stands to its end.
  std::istringstream in("prefix" + readFile(path));
  in.seekg(6);
  PbstreamReadInfo info;
  const PoseGraphMap back = readPbstream(in, "bytes in memory", {}, &info);
  expectMapsEqual(map, back);
  EXPECT_EQ(info.path, "bytes in memory");
  EXPECT_EQ(info.file_size, fs::file_size(path));
  std::istringstream cut(readFile(path).substr(0, 100));
  try {
    readPbstream(cut, "bytes in memory");
    FAIL() << "accepted a truncated stream";
  } catch (const PbstreamError& e) {
    EXPECT_NE(std::string(e.what()).find("pbstream 'bytes in memory': record"), std::string::npos) << e.what();
  }
}

TEST(PbstreamRoundTrip, RewritesACartographerFileLosslessly) {
  const PoseGraphMap map = readPbstream(kCartographerFile);
  const std::string path = scratchDir() + "/rewritten.pbstream";
  const auto t0 = std::chrono::steady_clock::now();
  writePbstream(map, path);
  const double write_s = seconds(t0);
  std::cout << "[timing] writing the Cartographer map back: " << write_s << " s, " << fs::file_size(path)
            << " bytes\n";
  const PoseGraphMap back = readPbstream(path);
  expectMapsEqual(map, back);
}

TEST(PbstreamWriter, RefusesAnInvalidMapAndLeavesNothingBehind) {
  const std::string dir = scratchDir() + "/refuse";
  fs::create_directories(dir);
  PoseGraphMap map = smallMap();
  map.submaps[0].grid.cells.pop_back();  // cells no longer num_x * num_y
  try {
    writePbstream(map, dir + "/bad.pbstream");
    FAIL() << "expected PbstreamError";
  } catch (const PbstreamError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pbstream"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("num_x_cells"), std::string::npos) << e.what();
  }
  map = smallMap();
  map.nodes[1].global_pose.rotation = Eigen::Quaterniond(0, 0, 0, 0);  // all-zero quaternion
  EXPECT_THROW(writePbstream(map, dir + "/bad.pbstream"), PbstreamError);
  map = smallMap();
  map.nodes[1].points[3].x() = std::numeric_limits<float>::infinity();
  EXPECT_THROW(writePbstream(map, dir + "/bad.pbstream"), PbstreamError);
  EXPECT_TRUE(fs::is_empty(dir)) << "no output and no temporary file may remain";
}

TEST(PbstreamWriter, FailsOnAnUnwritableFolderNamingTheFile) {
  try {
    writePbstream(smallMap(), "/nonexistent_folder_ogm2pgbm/x.pbstream");
    FAIL() << "expected PbstreamError";
  } catch (const PbstreamError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_folder_ogm2pgbm/x.pbstream"), std::string::npos) << e.what();
  }
}

TEST(PbstreamWriter, ReplacesAnExistingFileAtomically) {
  const std::string path = scratchDir() + "/replace.pbstream";
  writeFile(path, "old contents");
  writePbstream(smallMap(), path);
  EXPECT_EQ(readPbstream(path).nodes.size(), 3u);
  for (const auto& e : fs::directory_iterator(scratchDir()))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

// --- real Cartographer output --------------------------------------------------------------------

TEST(PbstreamReader, LoadsCartographerWrittenPbstream) {
  PbstreamReadInfo info;
  const auto t0 = std::chrono::steady_clock::now();
  const PoseGraphMap map = readPbstream(kCartographerFile, {}, &info);
  std::cout << "[timing] reading " << kCartographerFile << ": " << seconds(t0) << " s\n";

  EXPECT_EQ(map.format_version, 2u);
  EXPECT_EQ(map.num_trajectories, 1);
  EXPECT_EQ(map.constraints.size(), 5384u);
  ASSERT_EQ(map.submaps.size(), 18u);
  ASSERT_EQ(map.nodes.size(), 1531u);
  EXPECT_EQ(info.num_trajectory_data, 1u);
  EXPECT_EQ(info.num_odometry_data, 9825u);
  EXPECT_EQ(map.num_skipped_records, 9826u);
  EXPECT_EQ(info.num_records, 3u + 18u + 1531u + 1u + 9825u);
  EXPECT_EQ(info.num_builder_options, 1u);

  // The file holds Cartographer's two active submaps at the end: the older one half full (91 of 180
  // range data), the newest with one. Both are unfinished; the 16 before them are finished.
  size_t finished = 0;
  for (const Submap& s : map.submaps) finished += s.finished;
  EXPECT_EQ(finished, 16u);
  EXPECT_FALSE(map.submaps[16].finished);
  EXPECT_FALSE(map.submaps[17].finished);
  EXPECT_EQ(map.submaps[17].num_range_data, 1);
  for (const Submap& s : map.submaps) {
    EXPECT_NEAR(s.grid.resolution, 0.05, 1e-6);
    EXPECT_EQ(s.grid.cells.size(), static_cast<size_t>(s.grid.num_x_cells) * s.grid.num_y_cells);
    size_t known = 0;
    for (uint16_t v : s.grid.cells) known += v != kUnknownCell;
    EXPECT_GT(known, 0u);
  }
  size_t points = 0, intra = 0;
  for (const TrajectoryNode& n : map.nodes) {
    points += n.points.size();
    EXPECT_GT(n.points.size(), 50u);
    EXPECT_LT(n.points.size(), 400u);
  }
  for (const Constraint& c : map.constraints) intra += c.tag == Constraint::Tag::kIntraSubmap;
  const double mean_points = static_cast<double>(points) / map.nodes.size();
  EXPECT_GT(mean_points, 180.0);
  EXPECT_LT(mean_points, 220.0);
  EXPECT_GT(intra, 0u);
  EXPECT_LT(intra, map.constraints.size());
  // Nodes are planar scans of a building: points within metres of the robot, all at the laser's height
  // above the tracking frame (0.467 m in this file).
  for (const TrajectoryNode& n : {map.nodes[0], map.nodes[100], map.nodes.back()}) {
    for (const Eigen::Vector3f& p : n.points) {
      EXPECT_LT(p.head<2>().norm(), 30.f);
      EXPECT_NEAR(p.z(), 0.467f, 0.0015f);
    }
  }
  // Global poses come from the pose graph: submap 0 is the map origin, the first node next to it.
  EXPECT_NEAR(map.submaps[0].global_pose.translation.norm(), 0.0, 1e-9);
  EXPECT_LT(map.nodes[0].global_pose.translation.norm(), 0.1);
  EXPECT_GT(map.nodes.back().global_pose.translation.norm(), 0.5);
  EXPECT_GT(fromUniversalTicks(map.nodes.back().timestamp), fromUniversalTicks(map.nodes.front().timestamp));

  const ValidationReport report = validate(map, &info);
  std::cout << report.toString();
  EXPECT_TRUE(report.ok()) << report.toString();
  ASSERT_FALSE(report.warnings.empty());
  EXPECT_NE(report.toString().find("unfinished submap"), std::string::npos);
  EXPECT_NE(report.toString().find("submap (0, 17)"), std::string::npos);
}

// --- validator -----------------------------------------------------------------------------------

TEST(PbstreamValidator, ReportsBrokenReferencesGridsAndPoses) {
  PoseGraphMap map = smallMap();
  EXPECT_TRUE(validate(map).ok()) << validate(map).toString();
  map.format_version = 3;
  map.constraints[0].submap_id.submap_index = 9;
  map.constraints[1].node_id.node_index = 9;
  map.submaps[0].grid.cells[2] |= kUpdateMarker;
  map.submaps[1].grid.known_max_x = 4;  // num_x_cells is 4
  map.submaps[1].grid.resolution = 0.0;
  map.nodes[2].local_pose.translation.x() = std::nan("");
  map.nodes[1].global_pose.rotation = Eigen::Quaterniond(0, 0, 0, 0);
  const std::string text = validate(map).toString();
  for (const char* expected : {"format version 3", "missing submap", "missing node", "bit 15",
                               "known cells box is outside", "resolution", "not finite", "unit quaternion"})
    EXPECT_NE(text.find(expected), std::string::npos) << "expected '" << expected << "' in\n" << text;
  EXPECT_GE(validate(map).errors.size(), 8u);
}

TEST(PbstreamValidator, ReportsRecordsWithoutPoseGraphPoses) {
  const PoseGraphMap map = smallMap();
  PbstreamReadInfo info;
  info.num_pose_graph_trajectories = 1;
  info.num_builder_options = 2;
  info.nodes_without_pose.push_back({0, 2});
  const ValidationReport report = validate(map, &info);
  EXPECT_EQ(report.errors.size(), 2u) << report.toString();
  EXPECT_NE(report.toString().find("node (0, 2)"), std::string::npos);
  EXPECT_NE(report.toString().find("builder options"), std::string::npos);
}

TEST(PbstreamValidator, WarnsAboutUnfinishedSubmapsWithoutFailing) {
  PoseGraphMap map = smallMap();  // submap 1 is unfinished
  const ValidationReport report = validate(map);
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(report.warnings.size(), 1u) << report.toString();
  EXPECT_NE(report.warnings[0].find("submap (0, 1)"), std::string::npos);
}

}  // namespace
}  // namespace ogm2pgbm
