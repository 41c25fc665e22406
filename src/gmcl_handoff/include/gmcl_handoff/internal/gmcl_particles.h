// MRPT's 2D Monte Carlo localization particles, remembering which old particle each new one was drawn
// from by KLD-sampling (the optimal filter draws its extra motion samples from that parent).
#pragma once

#include <mrpt/slam/CMonteCarloLocalization2D.h>

#include <vector>

namespace gmcl_handoff::internal {

class GmclParticles : public mrpt::slam::CMonteCarloLocalization2D {
 public:
  using mrpt::slam::CMonteCarloLocalization2D::CMonteCarloLocalization2D;

  // Parent index of every particle after the last KLD resampling; empty if the set was not replaced.
  const std::vector<size_t>& parents() const { return parents_; }
  void clearParents() { parents_.clear(); }

  void PF_SLAM_implementation_replaceByNewParticleSet(
      CParticleList& old_particles, const std::vector<mrpt::math::TPose3D>& new_particles,
      const std::vector<double>& new_weights, const std::vector<size_t>& derived_from) const override {
    parents_ = derived_from;
    mrpt::slam::CMonteCarloLocalization2D::PF_SLAM_implementation_replaceByNewParticleSet(
        old_particles, new_particles, new_weights, derived_from);
  }

 private:
  mutable std::vector<size_t> parents_;
};

}  // namespace gmcl_handoff::internal
