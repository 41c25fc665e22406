#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "ogm2pgbm/submap_builder.h"

using namespace ogm2pgbm;

namespace {

// Probability of the submap cell containing world point (x, y); -1 when outside or unknown.
double probabilityAt(const SubmapGrid& g, double x, double y) {
  int xi, yi;
  if (!g.cellIndex({x, y}, &xi, &yi)) return -1.0;
  return g.probability(xi, yi);
}

RangeData beam(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  RangeData d;
  d.origin = from;
  d.returns.push_back(to);
  return d;
}

}  // namespace

TEST(ProbabilityGridBuilder, HitsAndMissesUseCartographersOdds) {
  ProbabilityGridBuilder b(0.05, {0.0, 0.0}, {2.0, 1.0}, 0.55, 0.49);
  b.insert(beam({0.025, 0.525}, {1.025, 0.525}));
  SubmapGrid g = b.finish();
  EXPECT_NEAR(probabilityAt(g, 1.025, 0.525), 0.55, 1e-3);  // first hit sets p_hit
  EXPECT_NEAR(probabilityAt(g, 0.525, 0.525), 0.49, 1e-3);  // first miss sets p_miss
  EXPECT_LT(probabilityAt(g, 1.525, 0.525), 0.0);           // beyond the hit: never observed
  // A second identical scan multiplies the odds: odds(0.55)^2.
  b.insert(beam({0.025, 0.525}, {1.025, 0.525}));
  g = b.finish();
  const double o = (0.55 / 0.45) * (0.55 / 0.45);
  EXPECT_NEAR(probabilityAt(g, 1.025, 0.525), o / (1 + o), 1e-3);
  // Many hits saturate at 0.9, many misses at 0.1.
  for (int i = 0; i < 100; ++i) b.insert(beam({0.025, 0.525}, {1.025, 0.525}));
  g = b.finish();
  EXPECT_NEAR(probabilityAt(g, 1.025, 0.525), 0.9, 1e-3);
  EXPECT_NEAR(probabilityAt(g, 0.525, 0.525), 0.1, 1e-3);
}

TEST(ProbabilityGridBuilder, ACellIsUpdatedOncePerScanHitsFirst) {
  ProbabilityGridBuilder b(0.05, {0.0, 0.0}, {2.0, 2.0}, 0.55, 0.49);
  RangeData d;
  d.origin = {0.025, 0.025};
  // Two beams end in the same cell; a third beam passes through that cell further on.
  d.returns = {{1.025, 0.025}, {1.03, 0.03}, {1.525, 0.025}};
  b.insert(d);
  const SubmapGrid g = b.finish();
  EXPECT_NEAR(probabilityAt(g, 1.025, 0.025), 0.55, 1e-3);  // one hit, not two, and the crossing miss ignored
}

TEST(ProbabilityGridBuilder, FinishedGridIsCroppedToKnownCellsInCartographerLayout) {
  ProbabilityGridBuilder b(0.1, {-5.0, -5.0}, {5.0, 5.0}, 0.55, 0.49);
  b.insert(beam({0.05, 0.05}, {1.05, 0.05}));  // cells x 0..10, y 0
  const SubmapGrid g = b.finish();
  EXPECT_EQ(g.num_x_cells, 1);   // spans y: one row
  EXPECT_EQ(g.num_y_cells, 11);  // spans x
  EXPECT_NEAR(g.max_x, 1.1, 1e-9);
  EXPECT_NEAR(g.max_y, 0.1, 1e-9);
  EXPECT_EQ(g.known_max_x, 0);
  EXPECT_EQ(g.known_max_y, 10);
  // Index 0 is the corner at max: the hit cell (largest x).
  EXPECT_NEAR(valueToCorrespondenceCost(g.cells[0]), 0.45, 1e-3);
  EXPECT_NEAR(valueToCorrespondenceCost(g.cells[10]), 0.51, 1e-3);
}

TEST(SubmapBuilder, ConsecutiveSubmapsOverlapByHalf) {
  SubmapOptions o;
  o.num_range_data = 10;
  const SubmapBuilder builder(o);
  const auto ranges = builder.submapRanges(0, 45);
  ASSERT_EQ(ranges.size(), 4u);  // [0,20) [10,30) [20,40) [30,45); [40,45) is contained in [30,45)
  EXPECT_EQ(ranges[0], std::make_pair(size_t(0), size_t(20)));
  EXPECT_EQ(ranges[1], std::make_pair(size_t(10), size_t(30)));
  EXPECT_EQ(ranges[3], std::make_pair(size_t(30), size_t(45)));
  EXPECT_EQ(builder.submapRanges(100, 5).size(), 1u);
  EXPECT_EQ(builder.submapRanges(100, 5)[0], std::make_pair(size_t(100), size_t(105)));
}

TEST(SubmapBuilder, NodesConstraintsAndSegments) {
  SubmapOptions o;
  o.num_range_data = 2;
  o.grid_model = GridModel::kInsertion;  // the layout is the same for both models
  SubmapBuildInput in;
  for (int i = 0; i < 7; ++i) {
    in.poses.push_back({0.5 * i, 1.0, 0.1 * i});
    in.scans.push_back(beam({0.5 * i, 1.0}, {0.5 * i, 3.0}));
    in.node_points.push_back({Eigen::Vector3f(2.0f, 0.0f, 0.0f)});
    in.timestamps.push_back(toUniversalTicks(100.0 + i));
  }
  in.segment_starts = {0, 5};  // a jump before node 5
  const PoseGraphMap m = SubmapBuilder(o).build(in);
  ASSERT_EQ(m.nodes.size(), 7u);
  // Segment [0,5): submaps [0,4) [2,5); segment [5,7): [5,7).
  ASSERT_EQ(m.submaps.size(), 3u);
  EXPECT_EQ(m.submaps[0].num_range_data, 4);
  EXPECT_EQ(m.submaps[2].num_range_data, 2);
  EXPECT_EQ(m.constraints.size(), 4u + 3 + 2);
  for (const auto& s : m.submaps) EXPECT_TRUE(s.finished);
  // No submap spans the jump.
  for (const auto& c : m.constraints)
    if (c.submap_id.submap_index == 2) {
      EXPECT_GE(c.node_id.node_index, 5);
    }
  // relative_pose is the node in the submap frame: submap 1 starts at node 2's position.
  for (const auto& c : m.constraints)
    if (c.submap_id.submap_index == 1 && c.node_id.node_index == 4) {
      EXPECT_NEAR(c.relative_pose.translation.x(), 1.0, 1e-12);
      EXPECT_NEAR(c.relative_pose.translation.y(), 0.0, 1e-12);
      EXPECT_NEAR(c.relative_pose.yaw(), 0.4, 1e-12);
      EXPECT_EQ(c.tag, Constraint::Tag::kIntraSubmap);
    }
  EXPECT_NEAR(m.nodes[3].global_pose.yaw(), 0.3, 1e-12);
  EXPECT_NEAR(fromUniversalTicks(m.nodes[6].timestamp), 106.0, 1e-6);
}

// --- the known-cells grid model -------------------------------------------------------------------------

namespace {

// 1 x 1 m at 0.05 m: free, a wall column at x cells 10..11 (x 0.5..0.6 m), the top row unknown.
bim_map_server::OccupancyMap wallMap() {
  bim_map_server::OccupancyMap m(20, 20, 0.05, 0.0, 0.0, bim_map_server::kFree);
  for (int y = 0; y < 20; ++y) m.at(10, y) = m.at(11, y) = bim_map_server::kOccupied;
  for (int x = 0; x < 20; ++x) m.at(x, 19) = bim_map_server::kUnknown;
  return m;
}

}  // namespace

TEST(LatticeReference, ClassifiesTheMapOnTheSubmapLattice) {
  const auto map = wallMap();
  const LatticeReference same = LatticeReference::fromMap(map, 0.05, {0.0, 0.0});
  EXPECT_EQ(same.at(9, 5), LatticeReference::kFree);
  EXPECT_EQ(same.at(10, 5), LatticeReference::kWall);
  EXPECT_EQ(same.at(11, 5), LatticeReference::kWall);
  EXPECT_EQ(same.at(12, 5), LatticeReference::kFree);
  EXPECT_EQ(same.at(5, 19), LatticeReference::kUnknown);
  EXPECT_EQ(same.at(-3, 5), LatticeReference::kUnknown);  // off the map
  // Coarser (0.15 m, shifted by 0.1 m): a lattice cell holding any wall is a wall, else free where any is free.
  const LatticeReference coarse = LatticeReference::fromMap(map, 0.15, {0.1, 0.0});
  EXPECT_EQ(coarse.at(2, 1), LatticeReference::kWall);  // x 0.4..0.55 holds wall cell 10 (0.5..0.55)
  EXPECT_EQ(coarse.at(1, 1), LatticeReference::kFree);  // x 0.25..0.4
  EXPECT_EQ(coarse.at(3, 1), LatticeReference::kWall);  // x 0.55..0.7 holds wall cell 11
  EXPECT_EQ(coarse.at(4, 1), LatticeReference::kFree);  // x 0.7..0.85
  EXPECT_EQ(coarse.at(4, 6), LatticeReference::kFree);  // y 0.9..1.05: row 18 free, row 19 unknown
  // Finer (0.025 m): every fine cell of a wall cell is a wall.
  const LatticeReference fine = LatticeReference::fromMap(map, 0.025, {0.0, 0.0});
  for (int ix = 20; ix < 24; ++ix) EXPECT_EQ(fine.at(ix, 7), LatticeReference::kWall) << ix;
  EXPECT_EQ(fine.at(19, 7), LatticeReference::kFree);
  EXPECT_EQ(fine.at(24, 7), LatticeReference::kFree);
}

TEST(ProbabilityGridBuilder, KnownCellsStateTheMapWhereverAScanTouches) {
  const auto map = wallMap();
  const LatticeReference reference = LatticeReference::fromMap(map, 0.05, {0.0, 0.0});
  ProbabilityGridBuilder b(0.05, {0.0, 0.0}, {1.0, 1.0}, 0.55, 0.49, {0.0, 0.0}, &reference);
  RangeData d;
  d.origin = {0.125, 0.525};
  d.returns = {{0.501, 0.525}};              // the wall's face
  d.misses = {{0.125, 0.975}, {0.26, 0.525}};  // into the unknown top row; a short miss
  b.insert(d);
  const SubmapGrid g = b.finish();
  EXPECT_NEAR(probabilityAt(g, 0.525, 0.525), 0.9, 1e-6);  // one hit: Cartographer's maximum at once
  EXPECT_NEAR(probabilityAt(g, 0.325, 0.525), 0.1, 1e-6);  // crossed once: its minimum
  EXPECT_NEAR(probabilityAt(g, 0.125, 0.825), 0.1, 1e-6);
  EXPECT_LT(probabilityAt(g, 0.125, 0.975), 0.0);          // touched, but the map does not know it
  EXPECT_LT(probabilityAt(g, 0.575, 0.525), 0.0);          // behind the face: never seen
  EXPECT_LT(probabilityAt(g, 0.325, 0.325), 0.0);          // beside the beams: never seen
  // Another scan changes nothing that is known: the grid states the map, not how often it was seen.
  b.insert(d);
  const SubmapGrid again = b.finish();
  EXPECT_EQ(again.cells, g.cells);
}

TEST(SubmapBuilder, TheKnownModelNeedsAReferenceOnItsLattice) {
  SubmapBuildInput in;
  in.poses = {{0.5, 0.5, 0.0}};
  in.scans = {beam({0.5, 0.5}, {0.9, 0.5})};
  in.node_points = {{Eigen::Vector3f(0.4f, 0.0f, 0.0f)}};
  in.timestamps = {kUtsEpochOffsetTicks};
  SubmapOptions o;  // kKnown by default
  EXPECT_THROW(SubmapBuilder(o).build(in), std::invalid_argument);
  const LatticeReference other = LatticeReference::fromMap(wallMap(), 0.1, {0.0, 0.0});
  in.reference = &other;
  EXPECT_THROW(SubmapBuilder(o).build(in), std::invalid_argument);  // 0.1 m lattice for 0.05 m submaps
  o.grid_model = GridModel::kInsertion;
  EXPECT_EQ(SubmapBuilder(o).build(in).submaps.size(), 1u);
}
