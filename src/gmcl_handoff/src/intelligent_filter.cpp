#include "gmcl_handoff/intelligent_filter.h"

#include <mrpt/math/wrap2pi.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace gmcl_handoff {

using mrpt::math::TPose2D;
using mrpt::math::wrapToPi;

TPose2D crossover(const TPose2D& low, const TPose2D& high, double alpha) {
  return {alpha * low.x + (1.0 - alpha) * high.x, alpha * low.y + (1.0 - alpha) * high.y,
          wrapToPi(high.phi + alpha * wrapToPi(low.phi - high.phi))};
}

TPose2D mutation(const TPose2D& low, const TPose2D& high, double alpha) {
  return {alpha * (2.0 * high.x - low.x) + (1.0 - alpha) * high.x,
          alpha * (2.0 * high.y - low.y) + (1.0 - alpha) * high.y,
          wrapToPi(high.phi - alpha * wrapToPi(low.phi - high.phi))};
}

std::vector<IntelligentMove> IntelligentFilter::propose(const std::vector<double>& weights,
                                                        const std::vector<TPose2D>& poses, std::mt19937_64& rng,
                                                        const std::function<bool(double, double)>& is_free) const {
  std::vector<IntelligentMove> moves;
  const size_t n = std::min(weights.size(), poses.size());
  if (n < 2 || fraction_ <= 0.0) return moves;
  const double mean = std::accumulate(weights.begin(), weights.begin() + n, 0.0) / static_cast<double>(n);
  std::vector<size_t> low, high;
  for (size_t i = 0; i < n; ++i) (weights[i] < mean ? low : high).push_back(i);
  if (low.empty() || high.empty()) return moves;
  std::shuffle(low.begin(), low.end(), rng);
  const size_t count = std::min(low.size(), static_cast<size_t>(std::lround(fraction_ * low.size())));
  std::uniform_int_distribution<size_t> pick_high(0, high.size() - 1);
  std::bernoulli_distribution mutate(std::clamp(mutation_probability_, 0.0, 1.0));
  for (size_t k = 0; k < count; ++k) {
    const size_t l = low[k], h = high[pick_high(rng)];
    IntelligentMove m;
    m.index = l;
    m.mutated = mutate(rng);
    m.pose = m.mutated ? mutation(poses[l], poses[h], alpha_) : crossover(poses[l], poses[h], alpha_);
    if (!is_free || is_free(m.pose.x, m.pose.y)) moves.push_back(m);
  }
  return moves;
}

}  // namespace gmcl_handoff
