// Global localization on a mirror-symmetric floor (sim::mirrorFloor): two identical wings either side of a
// stair core, one asymmetric feature (an alcove) at the far end of one wing. Until the robot has seen the
// far end, every scan is explained as well in the mirror-image wing; a particle filter still converges to
// one of the two (resampling drops the other), and a covariance gate alone hands that one off. The place
// gate waits: no hand-off before the robot has seen the feature (or, in the other wing, the plain wall
// where the feature's image would be); then the hand-off is in the true wing, in 30 of 30 seeds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "gmcl_handoff/gmcl_filter.h"
#include "gmcl_handoff/handoff_monitor.h"
#include "gmcl_handoff/simulation.h"
#include "ogm2pgbm/statistics.h"

namespace gmcl_handoff {
namespace {

TEST(MirrorFloor, NoHandoffBeforeTheFeatureIsSeenThenTheTrueWingInEverySeed) {
  const sim::MirrorFloor floor = sim::mirrorFloor();
  const int seeds = 30;
  int handed_off = 0, true_wing = 0, collapsed_early = 0;
  std::vector<double> waits;
  for (int seed = 1; seed <= seeds; ++seed) {
    const sim::MirrorRun m = sim::mirrorRun(floor, static_cast<uint64_t>(seed));
    GmclConfig c;
    c.seed = static_cast<uint32_t>(seed);
    c.energy.threads = 1;
    // Fewer particles than the defaults (20 000 / 5 000) keep the 30 runs within half a minute of CPU on this
    // 300 m2 floor; a sparser set drops the other wing sooner, which is the gate's harder case. The defaults
    // are measured by gmcl_benchmark --mirror.
    c.spread_particles = 8000;
    c.max_particles = 2000;
    GmclFilter f(c);
    f.setMap(floor.map);
    f.requestGlobalLocalization();
    HandoffMonitor monitor(c.handoff);
    const double inf = std::numeric_limits<double>::infinity();
    double seen = inf, handoff = inf, error = inf, collapsed = inf;
    for (size_t k = 0; k < m.run.steps.size() && !std::isfinite(seen); ++k)
      if (m.seen[k]) seen = m.run.steps[k].t;
    for (size_t k = 0; k < m.run.steps.size(); ++k) {
      const sim::Step& s = m.run.steps[k];
      const UpdateReport rep = f.process({s.odom.x, s.odom.y, s.odom.yaw}, sim::toRangeScan(m.run, s));
      if (!rep.updated) continue;
      if (rep.spread) monitor.onFilterReset();
      const GmclEstimate& e = f.estimate();
      const double err = std::hypot(e.pose.x - s.truth.x, e.pose.y - s.truth.y);
      const double t = c.handoff.cov_threshold;
      // What the covariance gate alone would have done: converged before the far end was in view.
      if (!std::isfinite(collapsed) && e.cov(0, 0) < t && e.cov(1, 1) < t && e.cov(2, 2) < t) collapsed = s.t;
      if (monitor.onEstimate(s.t, e.cov, e.match_score, e.places)) {
        handoff = s.t, error = err;
        break;  // what follows the hand-off is the graph localizer's
      }
    }
    const double t0 = m.run.steps.front().t;
    std::printf("seed %2d (%s wing): far end seen at %5.2f s, covariance converged at %5.2f s, hand-off at %5.2f s "
                "(%.2f s after seeing it), %.2f m off\n",
                seed, m.plus_wing ? "+x" : "-x", seen - t0, collapsed - t0, handoff - t0, handoff - seen, error);
    EXPECT_TRUE(std::isfinite(seen)) << "seed " << seed << ": the route never shows the far end";
    EXPECT_GE(handoff, seen) << "seed " << seed << ": handed off before the scans could tell the wings apart";
    handed_off += std::isfinite(handoff);
    true_wing += error < 0.5;
    collapsed_early += collapsed < seen;
    if (std::isfinite(handoff)) waits.push_back(handoff - seen);
  }
  std::printf("%d of %d seeds handed off, %d in the true wing (within 0.5 m); the covariance alone had converged "
              "before the far end was seen in %d; hand-off after seeing it: median %.2f s, max %.2f s\n",
              handed_off, seeds, true_wing, collapsed_early, ogm2pgbm::percentile(waits, 0.5),
              ogm2pgbm::percentile(waits, 1.0));
  EXPECT_EQ(true_wing, seeds);
  // The floor does fool a covariance gate: the filter converged before the far end was in view in most seeds.
  EXPECT_GE(collapsed_early, seeds / 2);
}

}  // namespace
}  // namespace gmcl_handoff
