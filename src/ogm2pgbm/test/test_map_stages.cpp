// Free space, skeleton, coverage and waypoints: the map-side stages of the pipeline.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "ogm2pgbm/coverage_planner.h"
#include "ogm2pgbm/free_space_mask.h"
#include "ogm2pgbm/skeleton.h"
#include "ogm2pgbm/waypoints.h"

using bim_map_server::OccupancyMap;
using namespace ogm2pgbm;

namespace {

// Two 4 x 3 m rooms joined by a 0.9 m door, walls 0.2 m, at 0.05 m; `outside` fills the rest.
OccupancyMap twoRooms(int8_t outside, bool door_to_outside = false) {
  OccupancyMap m(240, 120, 0.05, 0.0, 0.0, outside);
  auto fill = [&](int x0, int y0, int x1, int y1, int8_t v) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) m.at(x, y) = v;
  };
  fill(20, 20, 220, 100, bim_map_server::kOccupied);
  fill(24, 24, 116, 96, bim_map_server::kFree);   // room A
  fill(120, 24, 216, 96, bim_map_server::kFree);  // room B
  fill(116, 50, 120, 68, bim_map_server::kFree);  // door A-B (0.9 m)
  if (door_to_outside) fill(216, 50, 220, 68, bim_map_server::kFree);  // door B-outside
  return m;
}

int components(const cv::Mat1b& mask) {
  cv::Mat labels;
  return cv::connectedComponents(mask, labels, 8) - 1;
}

}  // namespace

TEST(FreeSpaceMask, InsideIsTheEnclosedFreeSpace) {
  const FreeSpace fs = FreeSpaceMask().compute(twoRooms(bim_map_server::kUnknown));
  EXPECT_FALSE(fs.touched_border);
  EXPECT_TRUE(fs.warning.empty());
  EXPECT_EQ(fs.num_components, 1);
  EXPECT_EQ(fs.inside_cells, 92u * 72 + 96 * 72 + 4 * 18);
}

TEST(FreeSpaceMask, WhiteOutsideIsTreatedAsOutsideWithAWarning) {
  const OccupancyMap m = twoRooms(bim_map_server::kFree, /*door_to_outside=*/true);
  const FreeSpace fs = FreeSpaceMask().compute(m);
  EXPECT_TRUE(fs.touched_border);
  EXPECT_FALSE(fs.warning.empty());
  // The rooms stay inside although room B opens to the outside through a 0.9 m door.
  EXPECT_EQ(fs.inside(60, 70), 255);   // room A
  EXPECT_EQ(fs.inside(60, 170), 255);  // room B
  EXPECT_EQ(fs.inside(5, 5), 0);       // outside
  EXPECT_EQ(fs.inside(60, 230), 0);    // outside, in front of the door
  EXPECT_GT(fs.inside_cells, 0.95 * (92 * 72 + 96 * 72));
  EXPECT_GT(fs.outside_free_cells, 10000u);
}

TEST(FreeSpaceMask, RoomsBehindClosedDoorsAreSeparateComponents) {
  OccupancyMap m = twoRooms(bim_map_server::kUnknown);
  for (int y = 50; y < 68; ++y)
    for (int x = 116; x < 120; ++x) m.at(x, y) = bim_map_server::kOccupied;
  const FreeSpace fs = FreeSpaceMask().compute(m);
  EXPECT_EQ(fs.num_components, 2);
}

TEST(FreeSpaceMask, AMapWithoutFreeSpaceHasNoInside) {
  const OccupancyMap m(50, 50, 0.05, 0, 0, bim_map_server::kUnknown);
  const FreeSpace fs = FreeSpaceMask().compute(m);
  EXPECT_EQ(fs.free_cells, 0u);
  EXPECT_EQ(fs.inside_cells, 0u);
}

TEST(Skeletonizer, KeepsEveryRegionConnectedAndThin) {
  const FreeSpace fs = FreeSpaceMask().compute(twoRooms(bim_map_server::kUnknown));
  const cv::Mat1b skel = Skeletonizer().thin(fs.inside);
  EXPECT_EQ(components(skel), 1);  // both rooms, through the door
  EXPECT_EQ(cv::countNonZero(skel & ~fs.inside), 0);
  // Thin: no 2 x 2 block of skeleton pixels.
  int blocks = 0;
  for (int y = 0; y + 1 < skel.rows; ++y)
    for (int x = 0; x + 1 < skel.cols; ++x)
      blocks += skel(y, x) && skel(y + 1, x) && skel(y, x + 1) && skel(y + 1, x + 1);
  EXPECT_EQ(blocks, 0);
  // The skeleton runs through the middle of each room (the medial axis of room A is y = 59.5 at x = 70).
  EXPECT_TRUE(skel(59, 70) || skel(60, 70));
  EXPECT_EQ(cv::countNonZero(skel.col(70)), 1);
}

TEST(Skeletonizer, AnLShapedCorridorStaysOneLine) {
  cv::Mat1b region(100, 100, uchar(0));
  cv::rectangle(region, cv::Rect(10, 10, 10, 80), cv::Scalar(255), cv::FILLED);
  cv::rectangle(region, cv::Rect(10, 80, 80, 10), cv::Scalar(255), cv::FILLED);
  const cv::Mat1b skel = Skeletonizer().thin(region);
  EXPECT_EQ(components(skel), 1);
  EXPECT_GT(cv::countNonZero(skel), 120);  // runs (nearly) the whole length of both legs
}

TEST(Skeletonizer, TinyRegionsKeepACell) {
  cv::Mat1b region(20, 20, uchar(0));
  region(5, 5) = region(5, 6) = region(6, 5) = region(6, 6) = 255;  // Zhang-Suen alone erases a 2 x 2 block
  region(15, 15) = 255;
  const cv::Mat1b skel = Skeletonizer().thin(region);
  EXPECT_EQ(components(skel), 2);
}

TEST(CoveragePlanner, VisitsEveryCellWithConnectedSteps) {
  cv::Mat1b region(60, 80, uchar(0));
  cv::rectangle(region, cv::Rect(5, 5, 70, 3), cv::Scalar(255), cv::FILLED);    // a corridor
  cv::rectangle(region, cv::Rect(20, 5, 3, 50), cv::Scalar(255), cv::FILLED);   // a branch
  cv::rectangle(region, cv::Rect(50, 5, 3, 40), cv::Scalar(255), cv::FILLED);   // another branch
  cv::rectangle(region, cv::Rect(70, 50, 5, 5), cv::Scalar(255), cv::FILLED);   // a separate room
  const auto paths = CoveragePlanner().plan(region);
  ASSERT_EQ(paths.size(), 2u);
  cv::Mat1b visited(region.size(), uchar(0));
  for (const auto& path : paths) {
    for (size_t i = 0; i < path.size(); ++i) {
      ASSERT_EQ(region(path[i]), 255);
      visited(path[i]) = 255;
      if (i > 0) {
        EXPECT_LE(std::abs(path[i].x - path[i - 1].x), 1);
        EXPECT_LE(std::abs(path[i].y - path[i - 1].y), 1);
      }
    }
  }
  EXPECT_EQ(cv::countNonZero(visited), cv::countNonZero(region));
  // Linear: every step enters a new cell or backtracks over one; at most twice the cells.
  EXPECT_LE(paths[0].size(), 2u * cv::countNonZero(region));
}

TEST(CoveragePlanner, ScalesToLargeRegions) {
  // 4 million cells: a quadratic planner would not finish here.
  cv::Mat1b region(2000, 2000, uchar(255));
  const auto paths = CoveragePlanner().plan(region);
  ASSERT_EQ(paths.size(), 1u);
  EXPECT_GE(paths[0].size(), 4000000u);
}

TEST(Waypoints, SpacedByDistanceAndFacingAlongThePath) {
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i <= 100; ++i) line.emplace_back(0.1 * i, 0.0);  // 10 m east
  for (int i = 1; i <= 50; ++i) line.emplace_back(10.0, 0.1 * i);  // then 5 m north
  WaypointOptions o;
  o.spacing = 0.5;
  o.smoothing_window = 0.0;
  const auto poses = decimateByDistance(line, o);
  // 30 spacings along 15 m, plus in-place rotation poses at the corner.
  int moves = 0;
  for (size_t i = 1; i < poses.size(); ++i) {
    const double d = std::hypot(poses[i].x - poses[i - 1].x, poses[i].y - poses[i - 1].y);
    if (d > 1e-9) {
      ++moves;
      EXPECT_NEAR(d, 0.5, 0.15);
    }
  }
  EXPECT_EQ(moves, 30);
  EXPECT_NEAR(poses.front().yaw, 0.0, 1e-9);
  EXPECT_NEAR(poses.back().yaw, M_PI / 2, 1e-9);
  EXPECT_NEAR(poses.back().y, 5.0, 1e-9);
}

TEST(Waypoints, DeadEndsTurnInPlaceInBoundedSteps) {
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i <= 30; ++i) line.emplace_back(0.1 * i, 0.0);
  for (int i = 29; i >= 0; --i) line.emplace_back(0.1 * i, 0.0);  // back again
  WaypointOptions o;
  o.spacing = 0.25;
  o.smoothing_window = 0.0;
  o.max_yaw_step = 0.5;
  const auto poses = decimateByDistance(line, o);
  for (size_t i = 1; i < poses.size(); ++i)
    EXPECT_LE(std::abs(std::remainder(poses[i].yaw - poses[i - 1].yaw, 2 * M_PI)), 0.5 + 1e-9);
  EXPECT_NEAR(std::abs(poses.back().yaw), M_PI, 1e-9);
}
