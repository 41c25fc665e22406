// OGM -> pose-graph map -> pbstream -> rendered OGM reproduces the input on the original project's maps.
#include <gtest/gtest.h>
#include <unistd.h>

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
};

RoundTrip roundTrip(const std::string& yaml, const Ogm2PgbmOptions& options = {}) {
  const OccupancyMap ogm = bim_map_server::loadMap(yaml);
  const Ogm2PgbmResult result = Ogm2PgbmPipeline(options).run(ogm);
  const std::string path = "/tmp/ogm2pgbm_round_trip_" + std::to_string(::getpid()) + ".pbstream";
  writePbstream(result.map, path);
  const PoseGraphMap back = readPbstream(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(validate(back).ok());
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
  std::printf("%s: %zu nodes, %zu submaps; %.2f %% of %zu visible wall cells recovered within one cell, "
              "%.3f %% of %zu free cells rendered occupied\n",
              yaml.c_str(), back.nodes.size(), back.submaps.size(), 100.0 * r.visible_occupied_recovered,
              r.visible_occupied, 100.0 * r.free_turned_occupied, r.free);
  return r;
}

}  // namespace

TEST(RoundTrip, ReproducesTheBimDerivedOgm) {
  const RoundTrip r = roundTrip(std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml");
  EXPECT_GT(r.visible_occupied, 3000u);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);
  EXPECT_LT(r.free_turned_occupied, 0.01);
}

TEST(RoundTrip, ReproducesTheScannedOgmThatIsWhiteOutside) {
  const RoundTrip r = roundTrip(std::string(SHARED_DATA_DIR) + "/ogm/gazeboMap.yaml");
  EXPECT_GT(r.visible_occupied, 2000u);
  EXPECT_GE(r.visible_occupied_recovered, 0.95);
  EXPECT_LT(r.free_turned_occupied, 0.01);
}
