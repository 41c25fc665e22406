// The renderer: synthetic submaps land at the right world cells (rotations, coarser outputs,
// overlapping evidence), and the real Cartographer map matches the building's OGM.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <opencv2/imgproc.hpp>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/submap_renderer.h"
#include "pbstream_test_util.h"

namespace ogm2pgbm {
namespace {

using bim_map_server::kFree;
using bim_map_server::kOccupied;
using bim_map_server::kUnknown;
using bim_map_server::OccupancyMap;
using testing::uniformGrid;

const uint16_t kFreeValue = correspondenceCostToValue(0.9f);      // p 0.1
const uint16_t kOccupiedValue = correspondenceCostToValue(0.1f);  // p 0.9

// A 2 m x 2 m submap at 0.1 m (max (1, 1)), all free but three occupied cells, with Cartographer's
// kind of local pose (a translation).
Submap syntheticSubmap(const Rigid3& global_pose) {
  Submap s;
  s.id = {0, 0};
  s.local_pose = Rigid3::from2D(0.3, 0.2, 0.0);
  s.global_pose = global_pose;
  s.grid = uniformGrid(20, 0.1, 1.0, 1.0, kFreeValue);
  for (auto [x, y] : {std::pair{2, 5}, std::pair{10, 10}, std::pair{19, 0}})
    s.grid.cells[static_cast<size_t>(20 * y + x)] = kOccupiedValue;
  return s;
}

TEST(SubmapRenderer, PlacesCellsOfASubmapRotatedBy90Degrees) {
  PoseGraphMap map;
  map.submaps.push_back(syntheticSubmap(Rigid3::from2D(5.0, -2.0, M_PI / 2)));
  SubmapRenderOptions options;
  options.frame = RenderFrame{0.1, 3.0, -4.0, 0.0, 40, 40};
  const OccupancyMap out = renderSubmaps(map, options);
  ASSERT_EQ(out.width, 40);
  ASSERT_EQ(out.height, 40);
  // Cell (x_idx 2, y_idx 5): local centre (1 - 5.5 * 0.1, 1 - 2.5 * 0.1) = (0.45, 0.75); minus the local
  // pose (0.3, 0.2) -> (0.15, 0.55); rotated by 90 deg -> (-0.55, 0.15); plus (5, -2) -> (4.45, -1.85),
  // the centre of output cell (14, 21).
  EXPECT_EQ(out.at(14, 21), kOccupied);
  // Cell (10, 10): local (-0.05, -0.05) -> (-0.35, -0.25) -> (0.25, -0.35) -> (5.25, -2.35): cell (22, 16).
  EXPECT_EQ(out.at(22, 16), kOccupied);
  // Cell (19, 0): local (0.95, -0.95) -> (0.65, -1.15) -> (1.15, 0.65) -> (6.15, -1.35): cell (31, 26).
  EXPECT_EQ(out.at(31, 26), kOccupied);
  EXPECT_EQ(out.count(kOccupied), 3u);
  EXPECT_EQ(out.count(kFree), 400u - 3u);
  EXPECT_EQ(out.count(kUnknown), 1600u - 400u);
}

TEST(SubmapRenderer, PlacesCellsOfASubmapRotatedBy30Degrees) {
  PoseGraphMap map;
  const Rigid3 global = Rigid3::from2D(-1.0, 2.0, M_PI / 6);
  map.submaps.push_back(syntheticSubmap(global));
  SubmapRenderOptions options;
  options.resolution = 0.025;  // finer than the submap: every output cell centre falls in one submap cell
  const OccupancyMap out = renderSubmaps(map, options);
  const Submap& s = map.submaps[0];
  for (auto [x, y] : {std::pair{2, 5}, std::pair{10, 10}, std::pair{19, 0}}) {
    const Eigen::Vector2d c = s.grid.cellCenter(x, y);
    const Eigen::Vector3d w = global * s.local_pose.inverse() * Eigen::Vector3d(c.x(), c.y(), 0.0);
    int ox, oy;
    ASSERT_TRUE(out.worldToCell(w.x(), w.y(), &ox, &oy)) << "cell " << x << ", " << y;
    EXPECT_EQ(out.at(ox, oy), kOccupied) << "cell " << x << ", " << y;
  }
  // Each 0.1 m submap cell covers about 16 output cells of 0.025 m.
  EXPECT_NEAR(static_cast<double>(out.count(kOccupied)), 3 * 16, 3 * 6);
  // The default frame is the bounding box of the rotated 2 m square: 2 (cos 30 + sin 30) = 2.73 m.
  EXPECT_NEAR(out.width * out.resolution, 2.73, 0.06);
  EXPECT_NEAR(std::fmod(std::abs(out.origin_x), 0.025), 0.0, 1e-9);
}

TEST(SubmapRenderer, KeepsThinWallsWhenRenderingCoarser) {
  PoseGraphMap map;
  Submap s;
  s.grid = uniformGrid(40, 0.05, 1.0, 1.0, kFreeValue);
  for (int x = 0; x < 40; ++x) s.grid.cells[static_cast<size_t>(40 * 17 + x)] = kOccupiedValue;  // one row of y_idx
  map.submaps.push_back(s);
  SubmapRenderOptions options;
  options.resolution = 0.2;
  const OccupancyMap out = renderSubmaps(map, options);
  EXPECT_EQ(out.width, 10);
  EXPECT_EQ(out.height, 10);
  // y_idx 17 is local x = 1 - 17.5 * 0.05 = 0.125: output column 5 (x from 0 to 0.2 m).
  for (int y = 0; y < out.height; ++y) EXPECT_EQ(out.at(5, y), kOccupied) << "row " << y;
  EXPECT_EQ(out.count(kOccupied), 10u);
}

TEST(SubmapRenderer, CombinesOverlappingSubmapsByLogOdds) {
  PoseGraphMap map;
  Submap a;
  a.grid = uniformGrid(10, 0.1, 0.5, 0.5, kOccupiedValue);
  Submap b = a;
  b.id.submap_index = 1;
  b.grid.cells.assign(100, kFreeValue);           // b contradicts a everywhere ...
  for (int i = 0; i < 50; ++i) b.grid.cells[static_cast<size_t>(i)] = kOccupiedValue;  // ... but the first half
  Submap c = b;
  c.id.submap_index = 2;
  c.finished = false;  // left out unless asked for
  c.grid.cells.assign(100, kFreeValue);
  map.submaps = {a, b, c};
  const OccupancyMap out = renderSubmaps(map);
  EXPECT_EQ(out.count(kOccupied), 50u);  // both say occupied
  EXPECT_EQ(out.count(kUnknown), 50u);   // 0.9 vs 0.1 cancels to 0.5
  SubmapRenderOptions options;
  options.include_unfinished = true;
  const OccupancyMap with_c = renderSubmaps(map, options);
  EXPECT_EQ(with_c.count(kOccupied), 50u);  // two occupied beat one free (2.2 + 2.2 - 2.2)
  EXPECT_EQ(with_c.count(kFree), 50u);      // 2.2 - 2.2 - 2.2
  // Weak evidence stays unknown: p 0.55 in one submap is between the thresholds.
  map.submaps = {a};
  map.submaps[0].grid.cells.assign(100, correspondenceCostToValue(0.45f));
  EXPECT_EQ(renderSubmaps(map).count(kUnknown), 100u);
}

TEST(SubmapRenderer, AppliesOutputFromMapAndSkipsUnknownCells) {
  PoseGraphMap map;
  Submap s = syntheticSubmap(Rigid3::from2D(0.0, 0.0, 0.0));
  s.grid.cells[0] = kUnknownCell;
  map.submaps.push_back(s);
  SubmapRenderOptions options;
  options.frame = RenderFrame{0.1, -20.0, -20.0, 0.0, 400, 400};
  const OccupancyMap plain = renderSubmaps(map, options);
  options.output_from_map = Rigid3::from2D(10.0, 0.0, 0.0);
  const OccupancyMap shifted = renderSubmaps(map, options);
  EXPECT_EQ(plain.count(kFree), 396u);
  EXPECT_EQ(shifted.count(kOccupied), 3u);
  for (int y = 0; y < 400; ++y)
    for (int x = 0; x + 100 < 400; ++x) ASSERT_EQ(plain.at(x, y), shifted.at(x + 100, y)) << x << ", " << y;
}

TEST(SubmapRenderer, RefusesMalformedGridsAndHugeOutputs) {
  PoseGraphMap map;
  Submap s = syntheticSubmap(Rigid3());
  s.grid.cells.pop_back();
  map.submaps.push_back(s);
  EXPECT_THROW(renderSubmaps(map), std::invalid_argument);
  map.submaps[0] = syntheticSubmap(Rigid3());
  Submap far = syntheticSubmap(Rigid3::from2D(1e7, 1e7, 0.0));
  far.id.submap_index = 1;
  map.submaps.push_back(far);
  EXPECT_THROW(renderSubmaps(map), std::invalid_argument);
  EXPECT_EQ(renderSubmaps(PoseGraphMap()).count(kUnknown), 1u);  // nothing to render: one unknown cell
}

// --- Cartographer's painter ---------------------------------------------------------------------------

TEST(CartographerPainter, MapsProbabilitiesToCartographersLogOddsIntegers) {
  EXPECT_EQ(cartographerLogOddsInteger(0.1), 1);
  EXPECT_EQ(cartographerLogOddsInteger(0.5), 128);
  EXPECT_EQ(cartographerLogOddsInteger(0.9), 255);
  EXPECT_EQ(cartographerLogOddsInteger(0.99), 255);  // clamped to Cartographer's limits
  EXPECT_EQ(cartographerLogOddsInteger(0.6), 151);   // logit 0.405 of [-2.197, 2.197] -> 150.4 + 1
}

TEST(CartographerPainter, PaintsDeltaThroughPremultipliedAlphaSubmapOverSubmap) {
  // Four cells in a row (y_idx 0..3): p 0.9, p 0.1, p 0.5, unknown; a second submap over the first two.
  auto submap = [](int index, std::vector<uint16_t> cells) {
    Submap s;
    s.id = {0, index};
    s.grid = uniformGrid(1, 0.1, 0.4, 0.1, kUnknownCell);  // 1 x 1 template, replaced below
    s.grid.num_x_cells = 1;
    s.grid.num_y_cells = static_cast<int>(cells.size());
    s.grid.cells = cells;
    s.grid.known_max_x = 0;
    s.grid.known_max_y = s.grid.num_y_cells - 1;
    return s;
  };
  PoseGraphMap map;
  map.submaps = {submap(0, {kOccupiedValue, kFreeValue, correspondenceCostToValue(0.5f), kUnknownCell})};
  SubmapRenderOptions options;
  options.frame = RenderFrame{0.1, 0.0, 0.0, 0.0, 4, 1};
  CartographerPainting one = paintLikeCartographer(map, options);
  // Cell x = 3 - y_idx (y_idx grows towards -x from max x 0.4).
  EXPECT_EQ(one.grey[3], 64);   // 128 x (1 - 127/255): one submap at p 0.9 paints p_occ 0.75
  EXPECT_EQ(one.grey[2], 255);  // 128 + 127: white
  EXPECT_EQ(one.grey[1], 127);  // p 0.5: alpha 1
  EXPECT_EQ(one.grey[0], 128);  // unknown: the background, not observed
  EXPECT_EQ(one.observed[0], 0);
  EXPECT_EQ(one.observed[3], 1);
  // Occupied over occupied darkens again; free over occupied greys out; occupied over free only halves white.
  map.submaps.push_back(submap(1, {kOccupiedValue, kOccupiedValue, kFreeValue, kUnknownCell}));
  const CartographerPainting two = paintLikeCartographer(map, options);
  EXPECT_EQ(two.grey[3], 32);
  EXPECT_EQ(two.grey[2], 128);  // 255 x 128/255: a contradicting wall leaves the cell unknown-grey
  EXPECT_EQ(two.grey[1], 254);  // 127 + 127
  map.submaps = {map.submaps[1], map.submaps[0]};
  map.submaps[0].id.submap_index = 0;
  map.submaps[1].id.submap_index = 1;
  EXPECT_EQ(paintLikeCartographer(map, options).grey[2], 191);  // 64 + 127: free over occupied, grey
  // renderSubmaps with the painter: graded as cartographer_occupancy_grid_node publishes it.
  options.painting = SubmapPainting::kCartographer;
  map.submaps = {submap(0, {kOccupiedValue, kFreeValue, correspondenceCostToValue(0.5f), kUnknownCell})};
  const OccupancyMap graded = renderSubmaps(map, options);
  EXPECT_EQ(graded.at(3, 0), 75);  // round((1 - 64/255) x 100)
  EXPECT_EQ(graded.at(2, 0), 0);
  EXPECT_EQ(graded.at(0, 0), kUnknown);
}

TEST(CartographerPainter, InterpolatesLikeCairoWhereTheOutputCellsAreNotTheSubmaps) {
  // 0.1 m cells, free but one wall row of y_idx 5 (local x 0.4..0.5).
  PoseGraphMap map;
  Submap s;
  s.grid = uniformGrid(10, 0.1, 1.0, 1.0, kFreeValue);
  for (int x = 0; x < 10; ++x) s.grid.cells[static_cast<size_t>(10 * 5 + x)] = kOccupiedValue;
  map.submaps.push_back(s);
  SubmapRenderOptions options;
  options.interpolate = true;
  options.frame = RenderFrame{0.1, 0.0, 0.0, 0.0, 10, 10};  // the submap's own cells: exact
  const CartographerPainting aligned = paintLikeCartographer(map, options);
  EXPECT_EQ(aligned.grey[10 * 5 + 4], 64);   // the wall (column x = 4)
  EXPECT_EQ(aligned.grey[10 * 5 + 3], 255);
  options.frame = RenderFrame{0.1, 0.05, 0.0, 0.0, 9, 10};  // half a cell off: every cell mixes two
  const CartographerPainting shifted = paintLikeCartographer(map, options);
  // Half wall (0, 63.5), half free (63.5, 0): 64 + 128 x (1 - 64/255) = 160, p 0.37: the wall greys out.
  EXPECT_NEAR(shifted.grey[9 * 5 + 3], 160, 1);  // +-1: the weights are 0.5 up to rounding
  EXPECT_NEAR(shifted.grey[9 * 5 + 4], 160, 1);
  EXPECT_EQ(shifted.grey[9 * 5 + 2], 255);
  options.frame = RenderFrame{0.1, 0.04, 0.0, 0.0, 9, 10};  // 0.4 of a cell off
  EXPECT_EQ(paintLikeCartographer(map, options).grey[9 * 5 + 4], 141);  // 0.6 wall: 51 + 128 x (1 - 76/255)
  options.interpolate = false;  // the nearest cell keeps the wall
  EXPECT_EQ(paintLikeCartographer(map, options).grey[9 * 5 + 4], 64);
  EXPECT_EQ(paintLikeCartographer(map, options).grey[9 * 5 + 3], 255);
}

// --- the real Cartographer map against the building's OGM -----------------------------------------

// Distance [m] from each OGM cell to the nearest occupied OGM cell.
cv::Mat distanceToOccupied(const OccupancyMap& ogm) {
  cv::Mat not_occupied(ogm.height, ogm.width, CV_8U);
  for (int y = 0; y < ogm.height; ++y)
    for (int x = 0; x < ogm.width; ++x) not_occupied.at<uint8_t>(y, x) = ogm.at(x, y) == kOccupied ? 0 : 255;
  cv::Mat dist;
  cv::distanceTransform(not_occupied, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return dist * ogm.resolution;
}

struct Pose2 {
  double x, y, yaw;
};

Eigen::Vector2d apply(const Pose2& t, const Eigen::Vector2d& p) {
  const double c = std::cos(t.yaw), s = std::sin(t.yaw);
  return {t.x + c * p.x() - s * p.y(), t.y + s * p.x() + c * p.y()};
}

// Mean distance (truncated at `cap`) of the points, moved by t, to the OGM's occupied cells.
double chamfer(const std::vector<Eigen::Vector2d>& points, size_t stride, const Pose2& t, const OccupancyMap& ogm,
               const cv::Mat& dist, double cap) {
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < points.size(); i += stride, ++n) {
    const Eigen::Vector2d q = apply(t, points[i]);
    int x, y;
    sum += ogm.worldToCell(q.x(), q.y(), &x, &y) ? std::min<double>(cap, dist.at<float>(y, x)) : cap;
  }
  return sum / std::max<size_t>(1, n);
}

// Estimates ogm_from_map by brute force over the heading (2 deg steps, translation seeded by the
// centroids and searched +-3 m), then a shrinking pattern search; no knowledge of the answer is used.
Pose2 alignToOgm(const std::vector<Eigen::Vector2d>& points, const OccupancyMap& ogm, const cv::Mat& dist) {
  Eigen::Vector2d centroid_a = Eigen::Vector2d::Zero(), centroid_b = Eigen::Vector2d::Zero();
  for (const auto& p : points) centroid_a += p;
  centroid_a /= static_cast<double>(points.size());
  size_t nb = 0;
  for (int y = 0; y < ogm.height; ++y)
    for (int x = 0; x < ogm.width; ++x)
      if (ogm.at(x, y) == kOccupied) {
        double wx, wy;
        ogm.cellCenter(x, y, &wx, &wy);
        centroid_b += Eigen::Vector2d(wx, wy);
        ++nb;
      }
  centroid_b /= static_cast<double>(nb);
  const size_t coarse_stride = std::max<size_t>(1, points.size() / 300);
  Pose2 best{0, 0, 0};
  double best_score = 1e9;
  for (int deg = 0; deg < 360; deg += 2) {
    const double yaw = deg * M_PI / 180.0;
    const Eigen::Vector2d seed = centroid_b - apply({0, 0, yaw}, centroid_a);
    for (int i = -15; i <= 15; ++i)
      for (int j = -15; j <= 15; ++j) {
        const Pose2 t{seed.x() + 0.2 * i, seed.y() + 0.2 * j, yaw};
        const double s = chamfer(points, coarse_stride, t, ogm, dist, 1.0);
        if (s < best_score) best_score = s, best = t;
      }
  }
  double step_t = 0.1, step_r = 1.0 * M_PI / 180.0;
  const size_t fine_stride = std::max<size_t>(1, points.size() / 3000);
  best_score = chamfer(points, fine_stride, best, ogm, dist, 0.3);
  while (step_t > 0.001) {
    bool improved = false;
    for (const Pose2& d : {Pose2{step_t, 0, 0}, Pose2{-step_t, 0, 0}, Pose2{0, step_t, 0}, Pose2{0, -step_t, 0},
                           Pose2{0, 0, step_r}, Pose2{0, 0, -step_r}}) {
      const Pose2 t{best.x + d.x, best.y + d.y, best.yaw + d.yaw};
      const double s = chamfer(points, fine_stride, t, ogm, dist, 0.3);
      if (s < best_score) best_score = s, best = t, improved = true;
    }
    if (!improved) step_t *= 0.5, step_r *= 0.5;
  }
  return best;
}

TEST(SubmapRenderer, RendersTheCartographerMapLikeTheBuildingsOgm) {
  const PoseGraphMap map = readPbstream(std::string(SHARED_DATA_DIR) + "/pbstream/ogm2pgbm_empty_office.pbstream");
  const auto t0 = std::chrono::steady_clock::now();
  const OccupancyMap rendered = renderSubmaps(map);
  std::cout << "[timing] rendering 16 finished submaps at 0.05 m: "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s, "
            << rendered.width << " x " << rendered.height << " cells\n";
  EXPECT_NEAR(rendered.resolution, 0.05, 1e-6);
  ASSERT_GT(rendered.count(kOccupied), 2000u);
  ASSERT_GT(rendered.count(kFree), 20 * rendered.count(kOccupied) / 2);

  const OccupancyMap ogm = bim_map_server::loadMap(std::string(SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml");
  ASSERT_NEAR(ogm.resolution, 0.035323, 1e-9);
  const cv::Mat dist = distanceToOccupied(ogm);

  std::vector<Eigen::Vector2d> occupied;
  for (int y = 0; y < rendered.height; ++y)
    for (int x = 0; x < rendered.width; ++x)
      if (rendered.at(x, y) == kOccupied) {
        double wx, wy;
        rendered.cellCenter(x, y, &wx, &wy);
        occupied.emplace_back(wx, wy);
      }
  const Pose2 t = alignToOgm(occupied, ogm, dist);
  std::cout << "[alignment] ogm_from_cartographer_map: x " << t.x << " m, y " << t.y << " m, yaw " << t.yaw
            << " rad (" << t.yaw * 180.0 / M_PI << " deg)\n";

  // Rendering's occupied cells within 2 cells at 0.05 m (0.1 m) of an OGM wall.
  size_t near = 0;
  for (const auto& p : occupied) {
    const Eigen::Vector2d q = apply(t, p);
    int x, y;
    near += ogm.worldToCell(q.x(), q.y(), &x, &y) && dist.at<float>(y, x) <= 0.1f;
  }
  const double fraction = static_cast<double>(near) / occupied.size();
  std::cout << "[alignment] " << 100.0 * fraction << " % of " << occupied.size()
            << " rendered occupied cells lie within 0.1 m of an OGM occupied cell\n";
  EXPECT_GE(fraction, 0.9);
  // The measure tells a wrong placement: 0.4 m off, far fewer cells are near a wall.
  size_t near_shifted = 0;
  for (const auto& p : occupied) {
    const Eigen::Vector2d q = apply({t.x + 0.4, t.y - 0.3, t.yaw}, p);
    int x, y;
    near_shifted += ogm.worldToCell(q.x(), q.y(), &x, &y) && dist.at<float>(y, x) <= 0.1f;
  }
  std::cout << "[alignment] shifted by (0.4, -0.3) m: " << 100.0 * near_shifted / occupied.size() << " %\n";
  EXPECT_LT(static_cast<double>(near_shifted) / occupied.size(), 0.75);

  // Rendered straight into the OGM's grid: compare cell for cell.
  SubmapRenderOptions options;
  options.frame = RenderFrame::of(ogm);
  options.output_from_map = Rigid3::from2D(t.x, t.y, t.yaw);
  const OccupancyMap in_ogm = renderSubmaps(map, options);
  ASSERT_EQ(in_ogm.width, ogm.width);
  size_t occ = 0, occ_near = 0, free = 0, free_agree = 0;
  for (int y = 0; y < ogm.height; ++y)
    for (int x = 0; x < ogm.width; ++x) {
      if (in_ogm.at(x, y) == kOccupied) {
        ++occ;
        occ_near += dist.at<float>(y, x) <= 0.1f;
      } else if (in_ogm.at(x, y) == kFree) {
        ++free;
        free_agree += ogm.at(x, y) == kFree;
      }
    }
  std::cout << "[cell-for-cell] occupied within 0.1 m of an OGM wall: " << 100.0 * occ_near / occ
            << " %, free cells free in the OGM: " << 100.0 * free_agree / free << " %\n";
  EXPECT_GE(static_cast<double>(occ_near) / occ, 0.9);
  EXPECT_GE(static_cast<double>(free_agree) / free, 0.9);

  // The reference for the renderer check our files pass (test_round_trip): Cartographer's painter on its own
  // SLAM map, unfinished submaps included as cartographer_pbstream_to_ros_map paints them, in the OGM's grid.
  // Its free space renders free, as ours must; its walls are where SLAM put them, up to 0.3 m off the building
  // in some rooms, so only part of the OGM's wall faces fall on its walls.
  SubmapRenderOptions painter;
  painter.include_unfinished = true;
  painter.output_from_map = Rigid3::from2D(t.x, t.y, t.yaw);
  const CartographerRenderCheck check = checkCartographerRendering(map, ogm, painter);
  std::cout << "[renderer check] the real Cartographer map: " << 100.0 * check.wallFacesOccupied() << " % of "
            << check.wall_faces << " visible wall faces painted occupied, " << 100.0 * check.freeCellsFree()
            << " % of " << check.free_cells << " free cells painted free\n";
  EXPECT_GE(check.freeCellsFree(), 0.97);  // 98.6 %
  EXPECT_GE(check.wallFacesOccupied(), 0.85);  // 90.1 %
  EXPECT_GT(check.wall_faces, 3000u);
}

}  // namespace
}  // namespace ogm2pgbm
