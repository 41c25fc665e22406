// OGM -> pose-graph map -> pbstream -> rendered OGM reproduces the input on the original project's maps and a
// bundled IFC storey, with our renderer and with Cartographer's painter.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/pbstream_writer.h"
#include "ogm2pgbm/pipeline.h"
#include "ogm2pgbm/submap_renderer.h"

using bim_map_server::OccupancyMap;
using namespace ogm2pgbm;

namespace {

struct RoundTrip {
  double visible_occupied_recovered = 0.0;  // fraction of wall cells seen from inside, recovered within 1 cell
  double free_turned_occupied = 0.0;        // fraction of free cells rendered occupied
  size_t visible_occupied = 0, free = 0;
  CartographerRenderCheck cartographer;     // how cartographer_pbstream_to_ros_map's painter shows the file
  CartographerRenderCheck cartographer_at_5cm;  // ... with -resolution 0.05 (its default)
};

RoundTrip roundTrip(const std::string& yaml, const Ogm2PgbmOptions& options = {}) {
  const OccupancyMap ogm = bim_map_server::loadMap(yaml);
  const Ogm2PgbmResult result = Ogm2PgbmPipeline(options).run(ogm);
  const std::string path = "/tmp/ogm2pgbm_round_trip_" + std::to_string(::getpid()) + ".pbstream";
  writePbstream(result.map, path);
  const PoseGraphMap back = readPbstream(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(validate(back).ok());
  // Layout as Cartographer's 2D defaults make it: a submap every num_range_data (90) nodes, each holding up to
  // twice that (two active submaps overlapping by half), nodes 0.2 m apart (its motion filter distance).
  const int n = options.submaps.num_range_data;
  for (size_t k = 0; k < back.submaps.size(); ++k) {
    EXPECT_LE(back.submaps[k].num_range_data, 2 * n);
    if (k + 1 < back.submaps.size()) {
      EXPECT_EQ(back.submaps[k].num_range_data, 2 * n) << "submap " << k;
    }
  }
  EXPECT_NEAR(std::hypot(back.nodes[1].global_pose.translation.x() - back.nodes[0].global_pose.translation.x(),
                         back.nodes[1].global_pose.translation.y() - back.nodes[0].global_pose.translation.y()),
              options.waypoints.spacing, 0.05);
  // Node k at the Unix epoch + k ticks: earlier than any live ROS time, node 0 at start_trajectory's ros::Time(0).
  if (options.node_timestamps == NodeTimestamps::kUnixEpoch) {
    size_t stamped = 0;
    for (size_t k = 0; k < back.nodes.size(); ++k) stamped += back.nodes[k].timestamp == kUtsEpochOffsetTicks + int64_t(k);
    EXPECT_EQ(stamped, back.nodes.size());
  }
  // The builder options a Cartographer run of this drive records, read back.
  EXPECT_EQ(back.builder_options.size(), 1u);
  if (!back.builder_options.empty()) {
    const TrajectoryBuilderRecord& b = back.builder_options[0];
    EXPECT_TRUE(b.has_2d_options);
    EXPECT_EQ(b.num_range_data, n);
    EXPECT_NEAR(b.resolution, back.submaps[0].grid.resolution, 1e-6);
    EXPECT_NEAR(b.motion_filter_max_distance_meters, options.waypoints.spacing, 1e-12);
    EXPECT_NEAR(b.max_range, options.sensor.range_max, 1e-6);
    EXPECT_EQ(b.sensors.size(), 2u);
    if (b.sensors.size() == 2) {
      EXPECT_EQ(b.sensors[1].type, TrajectoryBuilderRecord::SensorId::Type::kOdometry);
    }
  }
  SubmapRenderOptions render;
  render.frame = RenderFrame::of(ogm);
  const OccupancyMap rendered = renderSubmaps(back, render);

  RoundTrip r;
  const cv::Mat1b& inside = result.free_space.inside;
  size_t recovered = 0, free_occupied = 0;
  for (int y = 1; y + 1 < ogm.height; ++y)
    for (int x = 1; x + 1 < ogm.width; ++x) {
      const int v = ogm.at(x, y);
      if (v == bim_map_server::kFree) {
        ++r.free;
        if (rendered.at(x, y) == bim_map_server::kOccupied) ++free_occupied;
      } else if (v == bim_map_server::kOccupied) {
        bool visible = false, found = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            visible |= inside(y + dy, x + dx) != 0;
            found |= rendered.at(x + dx, y + dy) == bim_map_server::kOccupied;
          }
        if (visible) {
          ++r.visible_occupied;
          recovered += found;
        }
      }
    }
  r.visible_occupied_recovered = static_cast<double>(recovered) / r.visible_occupied;
  r.free_turned_occupied = static_cast<double>(free_occupied) / r.free;
  SubmapRenderOptions painter;
  painter.include_unfinished = true;  // as cartographer_pbstream_to_ros_map
  r.cartographer = checkCartographerRendering(back, ogm, painter);
  std::printf("%s: Cartographer's painter: %.2f %% of %zu visible wall faces occupied (p >= 0.65), %.2f %% of %zu "
              "free cells inside free (p <= 0.196)\n",
              yaml.c_str(), 100.0 * r.cartographer.wallFacesOccupied(), r.cartographer.wall_faces,
              100.0 * r.cartographer.freeCellsFree(), r.cartographer.free_cells);
  // As `cartographer_pbstream_to_ros_map -resolution 0.05` paints it: resampled through cairo's filter where the
  // submaps are not at 0.05 m.
  painter.resolution = 0.05;
  painter.interpolate = true;
  r.cartographer_at_5cm = checkCartographerRendering(back, ogm, painter);
  std::printf("%s: ... painted at 0.05 m: %.2f %% wall faces occupied, %.2f %% free cells free\n", yaml.c_str(),
              100.0 * r.cartographer_at_5cm.wallFacesOccupied(), 100.0 * r.cartographer_at_5cm.freeCellsFree());
  std::printf("%s: %zu nodes, %zu submaps; %.2f %% of %zu visible wall cells recovered within one cell, "
              "%.3f %% of %zu free cells rendered occupied\n",
              yaml.c_str(), back.nodes.size(), back.submaps.size(), 100.0 * r.visible_occupied_recovered,
              r.visible_occupied, 100.0 * r.free_turned_occupied, r.free);
  return r;
}

}  // namespace

// What cartographer_pbstream_to_ros_map must show of our file: the building's walls occupied, its free space free.
void expectCartographerRendersTheBuilding(const RoundTrip& r) {
  EXPECT_GE(r.cartographer.wallFacesOccupied(), 0.95);
  EXPECT_GE(r.cartographer.freeCellsFree(), 0.97);
  // Its default resolution: free space stays free however it is resampled.
  EXPECT_GE(r.cartographer_at_5cm.freeCellsFree(), 0.97);
}

TEST(RoundTrip, ReproducesTheBimDerivedOgm) {
  const RoundTrip r = roundTrip(std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml");
  EXPECT_GT(r.visible_occupied, 3000u);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);
  EXPECT_LT(r.free_turned_occupied, 0.01);
  expectCartographerRendersTheBuilding(r);
}

TEST(RoundTrip, ReproducesTheScannedOgmThatIsWhiteOutside) {
  const RoundTrip r = roundTrip(std::string(SHARED_DATA_DIR) + "/ogm/gazeboMap.yaml");
  EXPECT_GT(r.visible_occupied, 2000u);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);
  EXPECT_LT(r.free_turned_occupied, 0.01);
  expectCartographerRendersTheBuilding(r);
  EXPECT_GE(r.cartographer_at_5cm.wallFacesOccupied(), 0.95);  // a 0.05 m map: its cells are the painter's
}

TEST(RoundTrip, ReproducesABundledIfcStorey) {
  const RoundTrip r = roundTrip(std::string(MAPS_DIR) + "/AC20-FZK-Haus/AC20-FZK-Haus_Erdgeschoss.yaml");
  EXPECT_GT(r.visible_occupied, 1000u);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);
  EXPECT_LT(r.free_turned_occupied, 0.01);
  expectCartographerRendersTheBuilding(r);
  EXPECT_GE(r.cartographer_at_5cm.wallFacesOccupied(), 0.95);
}

// The insertion model stays available and is what it was: SLAM-like grids in which free space crossed by few beams
// stays grey in Cartographer's rendering (81 % of OGM_empty's free cells free with nodes 0.2 m apart, 73 % with the
// former 0.25 m).
TEST(RoundTrip, TheInsertionModelLeavesLittleSeenFreeSpaceGrey) {
  Ogm2PgbmOptions options;
  options.submaps.grid_model = GridModel::kInsertion;
  const RoundTrip r = roundTrip(std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml", options);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);  // our renderer sums the evidence: still the building
  EXPECT_LT(r.cartographer.freeCellsFree(), 0.85);
  // Painted at 0.05 m as the issue measured it with the real tool (51 % of the wall faces, 73 % of the free
  // cells with nodes 0.25 m apart): the model of its resampling agrees.
  EXPECT_LT(r.cartographer_at_5cm.wallFacesOccupied(), 0.7);
  EXPECT_LT(r.cartographer_at_5cm.freeCellsFree(), 0.85);
}

// ifc2ogm may shift a map's grid by a sub-cell phase (walls on cell boundaries). The rendering the graph
// localizer matches against (FrozenMap: the submaps fused onto a grid placed by the renderer) keeps that
// lattice: every cell lands where the OGM has it, not resampled onto multiples of the resolution (which moves
// each face by the phase).
TEST(RoundTrip, AMapOffTheResolutionsMultiplesRendersOnItsOwnLattice) {
  OccupancyMap ogm = bim_map_server::loadMap(std::string(MAPS_DIR) + "/AC20-FZK-Haus/AC20-FZK-Haus_Erdgeschoss.yaml");
  ogm.origin_x += 0.0173;
  ogm.origin_y -= 0.031;
  const Ogm2PgbmResult result = Ogm2PgbmPipeline(Ogm2PgbmOptions{}).run(ogm);
  const OccupancyMap rendered = renderSubmaps(result.map, SubmapRenderOptions{});
  const double res = ogm.resolution;
  ASSERT_NEAR(rendered.resolution, res, 1e-12);
  auto offLattice = [res](double d) { return std::abs(std::remainder(d, res)); };
  EXPECT_LT(offLattice(rendered.origin_x - ogm.origin_x), 1e-6);
  EXPECT_LT(offLattice(rendered.origin_y - ogm.origin_y), 1e-6);
  size_t walls = 0, same = 0, free = 0, free_same = 0;
  const cv::Mat1b& inside = result.free_space.inside;
  for (int y = 1; y + 1 < ogm.height; ++y)
    for (int x = 1; x + 1 < ogm.width; ++x) {
      const int v = ogm.at(x, y);
      const int rx = static_cast<int>(std::floor((ogm.origin_x + (x + 0.5) * res - rendered.origin_x) / res));
      const int ry = static_cast<int>(std::floor((ogm.origin_y + (y + 0.5) * res - rendered.origin_y) / res));
      const bool in = rx >= 0 && ry >= 0 && rx < rendered.width && ry < rendered.height;
      if (v == bim_map_server::kOccupied && inside(y, x - 1) + inside(y, x + 1) + inside(y - 1, x) + inside(y + 1, x)) {
        ++walls;
        same += in && rendered.at(rx, ry) == bim_map_server::kOccupied;
      } else if (v == bim_map_server::kFree && inside(y, x)) {
        ++free;
        free_same += in && rendered.at(rx, ry) == bim_map_server::kFree;
      }
    }
  std::printf("off-lattice map: %zu of %zu visible wall cells and %zu of %zu free cells rendered at the same cell\n",
              same, walls, free_same, free);
  EXPECT_GT(walls, 1000u);
  EXPECT_GE(static_cast<double>(same) / walls, 0.99);
  EXPECT_GE(static_cast<double>(free_same) / free, 0.99);
}
