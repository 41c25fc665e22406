// GMCL's intelligent filter: the genetic operators and which particles they move.
#include <gtest/gtest.h>

#include <set>

#include "gmcl_handoff/intelligent_filter.h"

namespace gmcl_handoff {
namespace {

using mrpt::math::TPose2D;

TEST(IntelligentFilter, CrossoverIsTheAlphaBlendOfLowAndHigh) {
  const TPose2D p = crossover({0, 0, 0.2}, {2, 4, 0.6}, 0.5);
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, 2.0, 1e-12);
  EXPECT_NEAR(p.phi, 0.4, 1e-12);
  const TPose2D q = crossover({0, 0, 0}, {4, 0, 0}, 0.25);  // 0.25 * 0 + 0.75 * 4
  EXPECT_NEAR(q.x, 3.0, 1e-12);
}

TEST(IntelligentFilter, MutationReflectsThroughTheHighParticle) {
  // alpha (2 p_h - p_l) + (1 - alpha) p_h with alpha 0.5: p_h + 0.5 (p_h - p_l).
  const TPose2D p = mutation({0, 0, 0.2}, {2, 4, 0.6}, 0.5);
  EXPECT_NEAR(p.x, 3.0, 1e-12);
  EXPECT_NEAR(p.y, 6.0, 1e-12);
  EXPECT_NEAR(p.phi, 0.8, 1e-12);
}

TEST(IntelligentFilter, YawBlendsAcrossPlusMinusPi) {
  const TPose2D p = crossover({0, 0, 3.0}, {0, 0, -3.0}, 0.5);
  EXPECT_NEAR(std::abs(p.phi), M_PI, 1e-9);  // the shorter arc, not 0
}

TEST(IntelligentFilter, MovesAThirdOfTheLowWeightParticlesTowardsHighOnes) {
  std::vector<double> w;
  std::vector<TPose2D> poses;
  for (int i = 0; i < 90; ++i) w.push_back(0.001), poses.push_back({10.0 + i, 0, 0});  // low
  for (int i = 0; i < 10; ++i) w.push_back(1.0), poses.push_back({0, 0, 0});            // high, at the origin
  std::mt19937_64 rng(1);
  const IntelligentFilter f(1.0 / 3.0, 0.5, 0.1);
  const auto moves = f.propose(w, poses, rng);
  ASSERT_EQ(moves.size(), 30u);
  std::set<size_t> moved;
  int mutated = 0;
  for (const auto& m : moves) {
    EXPECT_LT(m.index, 90u);  // only low-weight particles move
    moved.insert(m.index);
    const double from = poses[m.index].x;
    EXPECT_NEAR(m.pose.x, m.mutated ? -0.5 * from : 0.5 * from, 1e-9);
    mutated += m.mutated;
  }
  EXPECT_EQ(moved.size(), 30u);
  EXPECT_LE(mutated, 12);  // probability 0.1
}

TEST(IntelligentFilter, DropsMovesIntoOccupiedSpaceAndDoesNothingWhenOff) {
  std::vector<double> w = {0.1, 0.1, 0.1, 1.0};
  std::vector<TPose2D> poses = {{1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {0, 0, 0}};
  std::mt19937_64 rng(1);
  EXPECT_TRUE(IntelligentFilter(1.0, 0.5, 0.0).propose(w, poses, rng, [](double, double) { return false; }).empty());
  EXPECT_TRUE(IntelligentFilter(0.0, 0.5, 0.1).propose(w, poses, rng).empty());
  EXPECT_EQ(IntelligentFilter(1.0, 0.5, 0.0).propose(w, poses, rng).size(), 3u);
  // Equal weights: nothing is low.
  EXPECT_TRUE(IntelligentFilter(1.0, 0.5, 0.0).propose({1, 1, 1}, {{}, {}, {}}, rng).empty());
}

}  // namespace
}  // namespace gmcl_handoff
