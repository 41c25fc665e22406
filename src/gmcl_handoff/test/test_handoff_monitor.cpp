// The hand-off protocol from GMCL's side: when it sends, sleeps, wakes and owns map -> odom.
#include <gtest/gtest.h>

#include "gmcl_handoff/handoff_monitor.h"

#include <limits>

namespace gmcl_handoff {
namespace {

using Phase = HandoffMonitor::Phase;
using Reaction = HandoffMonitor::Reaction;

mrpt::math::CMatrixDouble33 cov(double v) {
  mrpt::math::CMatrixDouble33 c;
  c.setZero();
  c(0, 0) = c(1, 1) = c(2, 2) = v;
  return c;
}

HandoffConfig config() {
  HandoffConfig c;
  c.min_updates = 3;
  return c;
}

// A spread (large covariance) for a few updates, then converged.
void converge(HandoffMonitor& m, double* t) {
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(m.onEstimate(*t += 0.2, cov(4.0)));
}

HandoffMonitor spreadMonitor(const HandoffConfig& c) {
  HandoffMonitor m(c);
  m.onFilterReset();
  return m;
}

// Converges, hands off, and goes dormant on the graph localizer's TRACKING; false if any step did not happen.
bool handOffAndSleep(HandoffMonitor& m, double* t) {
  converge(m, t);
  return m.onEstimate(*t += 0.2, cov(0.01)) &&
         m.onPeerStatus(*t, LocalizerState::kTracking, false) == Reaction::kGoDormant;
}

TEST(HandoffMonitor, HandsOffOnceAfterTheSpreadConverges) {
  HandoffMonitor m(config());
  m.onFilterReset();
  double t = 0;
  converge(m, &t);
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_EQ(m.phase(), Phase::kAwaitingConfirmation);
  EXPECT_FALSE(m.tfFrozen());  // no graph localizer has reported: nobody would take over
  m.onPeerStatus(t, LocalizerState::kIdle, false);
  EXPECT_TRUE(m.tfFrozen());
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));  // once
  EXPECT_EQ(m.handoffsSent(), 1);
}

TEST(HandoffMonitor, NotArmedBeforeTheParticlesWereSpread) {
  HandoffMonitor m(config());  // no (re)initialization yet
  double t = 0;
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));
}

TEST(HandoffMonitor, HandsOffAfterMinUpdatesEvenIfTheFirstViewWasDistinctive) {
  HandoffMonitor m(config());
  m.onFilterReset();
  double t = 0;
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));  // converged at the first update already
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));   // min_updates = 3
}

TEST(HandoffMonitor, NeedsAllThreeVariancesBelowTheThreshold) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  converge(m, &t);
  auto c = cov(0.01);
  c(2, 2) = 0.06;  // yaw still uncertain
  EXPECT_FALSE(m.onEstimate(t += 0.2, c));
  c(2, 2) = 0.01;
  c(1, 1) = 0.05;  // not below
  EXPECT_FALSE(m.onEstimate(t += 0.2, c));
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.049)));
}

TEST(HandoffMonitor, WaitsUntilTheMapExplainsEnoughOfTheScan) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  converge(m, &t);
  const double gate = config().min_match_score;
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01), gate - 0.05));  // converged, but in a look-alike room
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.01), gate + 0.05));
}

TEST(HandoffMonitor, WaitsUntilOnePlaceIsLeftAndTheEstimateIsAtIt) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  converge(m, &t);
  PlaceSummary places;
  places.tracked = true;
  places.count = 2;  // the mirror-image wing still explains the scans: a small covariance is no answer
  places.at_best = true;
  places.log_ratio = 3.0;
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01), 1.0, places));
  EXPECT_NE(m.describe().find("2 places still explain the scans"), std::string::npos) << m.describe();
  places.count = 1;
  places.at_best = false;  // one left, but the particles sit elsewhere
  places.log_ratio = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01), 1.0, places));
  places.at_best = true;
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.01), 1.0, places));
  // Untracked (place_tracking false): the covariance decides, as before.
  HandoffMonitor u = spreadMonitor(config());
  converge(u, &t);
  places.tracked = false;
  places.count = 5;
  EXPECT_TRUE(u.onEstimate(t += 0.2, cov(0.01), 1.0, places));
}

TEST(HandoffMonitor, GoesDormantOnTrackingAndStopsPublishingTf) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  converge(m, &t);
  EXPECT_TRUE(m.publishesTf());
  // The graph localizer reporting TRACKING before any hand-off does not count.
  EXPECT_EQ(m.onPeerStatus(t, LocalizerState::kTracking, false), Reaction::kNone);
  ASSERT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_EQ(m.onPeerStatus(t += 0.5, LocalizerState::kTracking, false), Reaction::kGoDormant);
  EXPECT_EQ(m.phase(), Phase::kDormant);
  EXPECT_FALSE(m.publishesTf());
  EXPECT_FALSE(m.processesScans());
  EXPECT_EQ(m.ownState(true), LocalizerState::kDormant);
  EXPECT_EQ(m.onPeerStatus(t += 0.5, LocalizerState::kTracking, true), Reaction::kNone);
}

TEST(HandoffMonitor, RetriesAfterATimeoutAndAcceptsALateConfirmation) {
  HandoffConfig c = config();
  c.timeout = 5.0;
  c.retry_interval = 2.0;
  HandoffMonitor m = spreadMonitor(c);
  double t = 0;
  converge(m, &t);
  ASSERT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));
  m.onTime(t += 4.0);
  EXPECT_EQ(m.phase(), Phase::kAwaitingConfirmation);
  m.onTime(t += 1.5);
  EXPECT_EQ(m.phase(), Phase::kLocalizing);
  EXPECT_EQ(m.timeouts(), 1);
  EXPECT_TRUE(m.publishesTf());
  EXPECT_FALSE(m.onEstimate(t += 1.0, cov(0.01)));  // within the retry interval
  EXPECT_TRUE(m.onEstimate(t += 1.5, cov(0.01)));   // retried
  m.onTime(t += 6.0);
  EXPECT_EQ(m.phase(), Phase::kLocalizing);
  EXPECT_EQ(m.onPeerStatus(t, LocalizerState::kTracking, false), Reaction::kGoDormant);
}

TEST(HandoffMonitor, WakesUpWhenTheGraphLocalizerIsLost) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  ASSERT_TRUE(handOffAndSleep(m, &t));
  EXPECT_EQ(m.onPeerStatus(t, LocalizerState::kTracking, true), Reaction::kNone);
  // Lost but still publishing: GMCL localizes again, but does not publish yet.
  EXPECT_EQ(m.onPeerStatus(t += 1, LocalizerState::kLost, true), Reaction::kWakeUp);
  EXPECT_TRUE(m.processesScans());
  EXPECT_FALSE(m.publishesTf());
  EXPECT_EQ(m.onPeerStatus(t += 0.1, LocalizerState::kLost, false), Reaction::kNone);
  EXPECT_TRUE(m.publishesTf());
  // A new episode: armed again by the relocalization's spread, hands off again.
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));
  converge(m, &t);
  EXPECT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_EQ(m.handoffsSent(), 2);
}

TEST(HandoffMonitor, SleepsAgainWhenTheGraphLocalizerRecoversByItself) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  ASSERT_TRUE(handOffAndSleep(m, &t));
  ASSERT_EQ(m.onPeerStatus(t += 1, LocalizerState::kLost, false), Reaction::kWakeUp);
  EXPECT_TRUE(m.publishesTf());
  // The map was only hidden for a while: the graph localizer regains track before GMCL hands off again.
  EXPECT_EQ(m.onPeerStatus(t += 3, LocalizerState::kTracking, false), Reaction::kGoDormant);
  EXPECT_FALSE(m.processesScans());
  EXPECT_EQ(m.handoffsSent(), 1);
  // A user's global localization (an ordinary episode) is not cut short by a tracking peer.
  m.onFilterReset();
  EXPECT_EQ(m.onPeerStatus(t += 1, LocalizerState::kTracking, false), Reaction::kNone);
  EXPECT_TRUE(m.processesScans());
}

TEST(HandoffMonitor, RelocalizesWhenTheGraphLocalizerCannotAlignTheHandoff) {
  HandoffMonitor m = spreadMonitor(config());
  double t = 0;
  converge(m, &t);
  ASSERT_TRUE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_EQ(m.onPeerStatus(t += 0.1, LocalizerState::kLost, false), Reaction::kNone);  // stale: not aligning yet
  EXPECT_EQ(m.phase(), Phase::kAwaitingConfirmation);
  EXPECT_EQ(m.onPeerStatus(t += 0.1, LocalizerState::kInitializing, false), Reaction::kNone);
  EXPECT_EQ(m.onPeerStatus(t += 0.5, LocalizerState::kLost, false), Reaction::kRejected);
  EXPECT_EQ(m.phase(), Phase::kLocalizing);
  EXPECT_TRUE(m.publishesTf());
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));  // a new episode: needs the spread again
  converge(m, &t);
  EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));  // and the retry interval
  t += 5.0;
  EXPECT_TRUE(m.onEstimate(t, cov(0.01)));
}

TEST(HandoffMonitor, DisabledNeverHandsOff) {
  HandoffConfig c = config();
  c.enabled = false;
  HandoffMonitor m = spreadMonitor(c);
  double t = 0;
  converge(m, &t);
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(m.onEstimate(t += 0.2, cov(0.01)));
  EXPECT_EQ(m.ownState(true), LocalizerState::kTracking);
}

TEST(HandoffMonitor, NeverPublishesWhileTheGraphLocalizerDoes) {
  HandoffMonitor m(config());
  EXPECT_TRUE(m.publishesTf());
  m.onPeerStatus(0, LocalizerState::kTracking, true);  // e.g. GMCL restarted while the graph tracks
  EXPECT_FALSE(m.publishesTf());
  EXPECT_TRUE(m.processesScans());
}

}  // namespace
}  // namespace gmcl_handoff
