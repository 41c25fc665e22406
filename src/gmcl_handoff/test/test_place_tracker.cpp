// The places that still explain the scans (PlaceTracker) on a likelihood with known peaks: the robot drives
// along x, each place's peak moves with it; the particles see only some of them.
#include <gtest/gtest.h>

#include <mrpt/math/wrap2pi.h>

#include <cmath>
#include <limits>
#include <vector>

#include "gmcl_handoff/place_tracker.h"

namespace gmcl_handoff {
namespace {

using mrpt::math::TPose2D;

// A peak of the scan log-likelihood: where a place is at update 0 (facing +x or -x), how well the scans of each
// update fit there (its height), falling off quadratically around it.
struct Peak {
  double x0, y, yaw;
  std::vector<double> height;  // per update
};

class World {
 public:
  explicit World(std::vector<Peak> peaks) : peaks_(std::move(peaks)) {}
  static constexpr double kStep = 0.2;  // m driven per update, along the robot's heading

  TPose2D at(const Peak& p, int update) const {
    const double d = kStep * update;
    return {p.x0 + d * std::cos(p.yaw), p.y + d * std::sin(p.yaw), p.yaw};
  }
  double logLikelihood(int update, const TPose2D& q) const {
    double best = -50.0;  // nowhere near a peak
    for (const Peak& p : peaks_) {
      const TPose2D c = at(p, update);
      const double dxy = std::hypot(q.x - c.x, q.y - c.y), dyaw = mrpt::math::wrapToPi(q.phi - c.phi);
      const double h = p.height[std::min<size_t>(update, p.height.size() - 1)];
      best = std::max(best, h - 40.0 * dxy * dxy - 400.0 * dyaw * dyaw);
    }
    return best;
  }
  const std::vector<Peak>& peaks() const { return peaks_; }

 private:
  std::vector<Peak> peaks_;
};

// Drives `updates` updates; `particles_at(update)` lists the peaks the particle set has a mode at (a few
// particles near each, 10 cm and 2 deg off).
template <class ParticlesAt, class Check>
void drive(PlaceTracker& tracker, const World& w, int updates, const ParticlesAt& particles_at, const Check& check) {
  for (int u = 0; u < updates; ++u) {
    std::vector<TPose2D> poses;
    std::vector<double> weights;
    for (size_t k : particles_at(u)) {
      const TPose2D c = w.at(w.peaks()[k], u);
      for (int i = 0; i < 5; ++i) {
        poses.push_back({c.x + 0.1 * (i - 2), c.y - 0.05, c.phi + 0.035});
        weights.push_back(w.logLikelihood(u, poses.back()));
      }
    }
    const TPose2D delta = u == 0 ? TPose2D(0, 0, 0) : TPose2D(World::kStep, 0, 0);
    tracker.update(delta, poses, weights, [&](const TPose2D& q) { return w.logLikelihood(u, q); },
                   [&](size_t back, const TPose2D& q) { return w.logLikelihood(u - static_cast<int>(back), q); },
                   static_cast<size_t>(std::min(u, 25)));
    check(u);
  }
}

PlaceConfig config() {
  PlaceConfig c;
  c.log_ratio = 30.0;
  return c;
}

// The mirror image: one wing at +x facing +x, the other at -x facing -x; equally good until update 30, where
// the scans fit the mirror 4 worse per update (the feature came into view).
World mirror(int feature_at = 30) {
  Peak truth{5.0, 0.0, 0.0, std::vector<double>(60, 0.5)};
  Peak image{-5.0, 0.0, M_PI, std::vector<double>(60, 0.5)};
  for (int u = feature_at; u < 60; ++u) image.height[u] = 0.5 - 4.0;
  return World({truth, image});
}

TEST(PlaceTracker, KeepsAPlaceTheParticlesLeftWhileTheScansCannotTellItApart) {
  const World w = mirror();
  PlaceTracker t(config());
  drive(t, w, 30, [](int u) { return u < 2 ? std::vector<size_t>{0, 1} : std::vector<size_t>{0}; }, [&](int u) {
    ASSERT_EQ(t.size(), 2u) << "update " << u;
    EXPECT_LT(t.logRatio(), 1.0) << "update " << u;  // level: the same fit at both
  });
  // Both places followed their peaks along the odometry and the scans.
  for (const Place& p : t.places()) {
    const bool plus = p.pose.x > 0;
    const TPose2D c = w.at(w.peaks()[plus ? 0 : 1], 29);
    EXPECT_NEAR(p.pose.x, c.x, 0.05);
    EXPECT_NEAR(p.pose.y, c.y, 0.05);
    EXPECT_EQ(p.in_particles, plus);
  }
}

TEST(PlaceTracker, DropsThePlaceOnceTheScansHaveToldItApart) {
  const World w = mirror(30);
  PlaceTracker t(config());
  int dropped_at = -1;
  drive(t, w, 60, [](int) { return std::vector<size_t>{0, 1}; }, [&](int u) {
    if (dropped_at < 0 && t.size() == 1) dropped_at = u;
  });
  // 4 per update: the mirror trails by more than 30 after the 8th update with the feature in view.
  EXPECT_EQ(dropped_at, 37);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_GT(t.places()[0].pose.x, 0.0);
  EXPECT_EQ(t.refuted(), 1);
  EXPECT_TRUE(std::isinf(t.logRatio()));
}

TEST(PlaceTracker, APlaceToldApartStaysApartWhenParticlesReturnToIt) {
  // The mirror fits worse only from update 10 to 19, then as well as the truth again.
  World w = mirror(10);
  Peak image = w.peaks()[1];
  for (int u = 20; u < 60; ++u) image.height[u] = 0.5;
  w = World({w.peaks()[0], image});
  PlaceTracker t(config());
  drive(t, w, 50, [](int) { return std::vector<size_t>{0, 1}; }, [&](int u) {
    if (u >= 18) {
      EXPECT_EQ(t.size(), 1u) << "update " << u;
    }
  });
  EXPECT_EQ(t.refuted(), 1);
}

TEST(PlaceTracker, APlaceFoundLaterIsJudgedOnTheRecentScans) {
  // Two late places, found by the particles at update 20: one that fit the last scans as well as the truth
  // (kept, level), one that fit them 3 worse each (its first scan alone would not rule it out).
  Peak truth{5.0, 0.0, 0.0, std::vector<double>(40, 0.5)};
  Peak alike{-5.0, 0.0, M_PI, std::vector<double>(40, 0.5)};
  Peak poor{5.0, 3.0, 0.0, std::vector<double>(40, 0.5 - 3.0)};
  const World w({truth, alike, poor});
  PlaceTracker t(config());
  drive(t, w, 21, [](int u) { return u < 20 ? std::vector<size_t>{0} : std::vector<size_t>{0, 1, 2}; }, [&](int u) {
    if (u < 20) {
      EXPECT_EQ(t.size(), 1u);
    }
  });
  ASSERT_EQ(t.size(), 2u);
  EXPECT_LT(t.logRatio(), 1.0);
  for (const Place& p : t.places()) EXPECT_LT(std::abs(p.pose.y), 0.5);  // not the poor one
}

TEST(PlaceTracker, ResetForgetsEverything) {
  const World w = mirror(0);
  PlaceTracker t(config());
  drive(t, w, 20, [](int) { return std::vector<size_t>{0, 1}; }, [](int) {});
  EXPECT_EQ(t.size(), 1u);
  t.reset();
  EXPECT_EQ(t.size(), 0u);
  EXPECT_EQ(t.refuted(), 0);
}

}  // namespace
}  // namespace gmcl_handoff
