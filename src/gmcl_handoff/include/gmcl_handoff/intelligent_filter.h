// GMCL's intelligent filter: genetic operators that move a share of the low-weight particles towards
// randomly chosen high-weight ones (crossover, or with a small probability mutation past them).
#pragma once

#include <mrpt/math/TPose2D.h>

#include <functional>
#include <random>
#include <vector>

namespace gmcl_handoff {

// Crossover p_l <- alpha * p_l + (1 - alpha) * p_h; yaw along the shorter arc.
mrpt::math::TPose2D crossover(const mrpt::math::TPose2D& low, const mrpt::math::TPose2D& high, double alpha);
// Mutation p_l <- alpha * (2 p_h - p_l) + (1 - alpha) * p_h: reflected through p_h, scaled by alpha.
mrpt::math::TPose2D mutation(const mrpt::math::TPose2D& low, const mrpt::math::TPose2D& high, double alpha);

struct IntelligentMove {
  size_t index = 0;           // the low-weight particle that moves
  mrpt::math::TPose2D pose;   // where it goes
  bool mutated = false;
};

// Chooses which low-weight particles move and where (GMCL's intelligent filter).
class IntelligentFilter {
 public:
  IntelligentFilter(double fraction, double alpha, double mutation_probability)
      : fraction_(fraction), alpha_(alpha), mutation_probability_(mutation_probability) {}

  // Low weight = below the mean weight 1/N, high = the rest. round(fraction * |low|) low particles,
  // chosen at random, each pair with a random high one; moves that would land outside free space
  // (`is_free`, may be empty) are dropped. `weights` need not be normalized.
  std::vector<IntelligentMove> propose(const std::vector<double>& weights,
                                       const std::vector<mrpt::math::TPose2D>& poses, std::mt19937_64& rng,
                                       const std::function<bool(double, double)>& is_free = nullptr) const;

 private:
  double fraction_, alpha_, mutation_probability_;
};

}  // namespace gmcl_handoff
