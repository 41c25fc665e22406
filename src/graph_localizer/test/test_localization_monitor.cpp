// The rviz panel's model: status reports of the two localizers in, the rows the panel shows out.
#include <gtest/gtest.h>

#include <cmath>

#include "graph_localizer/localization_monitor.h"

namespace graph_localizer {
namespace {

constexpr uint8_t kIdle = 0, kInitializing = 1, kTracking = 2, kLost = 3, kDormant = 4;

StatusReport report(const std::string& who, double stamp, uint8_t state, bool publishing, const std::string& event = "",
                    const std::string& message = "") {
  StatusReport r;
  r.localizer = who;
  r.stamp = stamp;
  r.state = state;
  r.publishing_tf = publishing;
  r.event = event;
  r.message = message;
  return r;
}

StatusReport withCovariance(StatusReport r, double xx, double xy, double yy, double yawyaw) {
  r.covariance = {xx, xy, 0.0, xy, yy, 0.0, 0.0, 0.0, yawyaw};
  return r;
}

// GMCL localizes and hands off; the graph localizer aligns the pose and takes over map -> odom.
void handOff(LocalizationMonitor* m) {
  StatusReport gmcl = report("gmcl", 5.0, kInitializing, true, "global localization");
  gmcl.publishing_tf_since = 5.0;
  m->addReport(gmcl);
  m->addReport(report("graph_localizer", 5.5, kIdle, false, "", "started: waiting for a hand-off"));
  gmcl = report("gmcl", 20.0, kTracking, true, "hand-off sent", "hand-off sent, waiting for graph_localizer TRACKING");
  gmcl.publishing_tf_since = 5.0;
  gmcl.match_score = 0.78f;
  m->addReport(gmcl);
  m->addReport(report("graph_localizer", 20.05, kInitializing, false, "hand-off received", "aligning the hand-off pose"));
  // Graph TRACKING, still not publishing while GMCL does; then GMCL goes dormant and the graph localizer publishes.
  m->addReport(report("graph_localizer", 20.6, kTracking, false, "initialized", "initialized"));
  gmcl = report("gmcl", 20.7, kDormant, false, "hand-off accepted", "dormant: the graph localizer is tracking");
  gmcl.match_score = 0.78f;
  m->addReport(gmcl);
  StatusReport graph = withCovariance(report("graph_localizer", 20.8, kTracking, true), 0.0004, 0.0, 0.0009,
                                      std::pow(0.5 * M_PI / 180.0, 2));
  graph.publishing_tf_since = 20.8;
  graph.match_score = 0.83;
  graph.line_agreement = 0.95;
  m->addReport(graph);
}

TEST(LocalizationMonitor, ShowsWhoPublishesMapToOdomAndSinceWhen) {
  LocalizationMonitor m;
  EXPECT_EQ(m.activeSummary(0.0), "no localizer status received yet");
  StatusReport gmcl = report("gmcl", 5.0, kInitializing, true);
  gmcl.publishing_tf_since = 4.0;
  m.addReport(gmcl);
  EXPECT_EQ(m.activeLocalizer(), "gmcl");
  EXPECT_EQ(m.activeSummary(10.0), "map -> odom: gmcl, since t=4.0 s (6 s)");
  handOff(&m);
  EXPECT_EQ(m.activeLocalizer(), "graph_localizer");
  EXPECT_EQ(m.activeSummary(20.8 + 125.0), "map -> odom: graph_localizer, since t=20.8 s (2 min 05 s)");
}

TEST(LocalizationMonitor, FallsBackToWhenItSawPublishingStart) {
  // A publisher that does not fill publishing_tf_since: the monitor says when it saw it start.
  LocalizationMonitor m;
  m.addReport(report("gmcl", 7.0, kInitializing, false));
  m.addReport(report("gmcl", 8.5, kInitializing, true));
  m.addReport(report("gmcl", 9.0, kTracking, true));
  EXPECT_EQ(m.activeSummary(10.0), "map -> odom: gmcl, seen since t=8.5 s (1 s)");
}

TEST(LocalizationMonitor, RowsPerLocalizerWithScoreLinesAndOneSigma) {
  LocalizationMonitor m;
  handOff(&m);
  const auto rows = m.localizerRows();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].localizer, "gmcl");  // first heard first
  EXPECT_EQ(rows[0].state, "dormant");
  EXPECT_EQ(rows[0].line_agreement, "-");  // GMCL matches no lines (NaN)
  EXPECT_EQ(rows[0].sigma_x, "-");         // no covariance in its last report
  EXPECT_FALSE(rows[0].active);
  EXPECT_EQ(rows[1].localizer, "graph_localizer");
  EXPECT_EQ(rows[1].state, "tracking");
  EXPECT_EQ(rows[1].score, "0.83");
  EXPECT_EQ(rows[1].line_agreement, "0.95");
  EXPECT_EQ(rows[1].sigma_x, "0.020 m");
  EXPECT_EQ(rows[1].sigma_y, "0.030 m");
  EXPECT_EQ(rows[1].sigma_yaw, "0.50 deg");
  EXPECT_TRUE(rows[1].active);
}

TEST(LocalizationMonitor, ListsTheHandOffNewestFirst) {
  LocalizationMonitor m(20);
  handOff(&m);
  const auto events = m.eventRows();
  std::vector<std::string> what;
  for (const auto& e : events) what.push_back(e.source + ": " + e.what);
  const std::vector<std::string> expected = {
      "map -> odom: graph_localizer took over", "gmcl: hand-off accepted", "graph_localizer: initialized",
      "graph_localizer: hand-off received", "gmcl: hand-off sent", "map -> odom: gmcl took over",
      "gmcl: global localization"};
  EXPECT_EQ(what, expected);
  EXPECT_EQ(events[0].reason, "from gmcl");
  EXPECT_EQ(events[0].time, "t=20.8 s");
  EXPECT_EQ(events[1].reason, "dormant: the graph localizer is tracking");
  EXPECT_EQ(events[2].reason, "");  // "initialized" says nothing beyond the event itself
}

TEST(LocalizationMonitor, LostShowsTheRuleThatFiredAndGmclTakingOver) {
  LocalizationMonitor m;
  handOff(&m);
  m.addReport(report("graph_localizer", 40.0, kLost, false, "lost", "lost: score 0.20 below 0.35 for 2.1 s"));
  m.addReport(report("gmcl", 40.1, kInitializing, true, "woken up",
                     "graph_localizer LOST: lost: score 0.20 below 0.35 for 2.1 s; now localizing"));
  const auto events = m.eventRows();
  ASSERT_GE(events.size(), 4u);
  EXPECT_EQ(events[0].what, "gmcl took over");
  EXPECT_EQ(events[1].what, "woken up");
  EXPECT_EQ(events[2].what, "nobody publishes");
  EXPECT_EQ(events[2].reason, "graph_localizer stopped: lost");
  EXPECT_EQ(events[0].reason, "from graph_localizer");
  EXPECT_EQ(events[3].source, "graph_localizer");
  EXPECT_EQ(events[3].what, "lost");
  EXPECT_EQ(events[3].reason, "score 0.20 below 0.35 for 2.1 s");
  EXPECT_EQ(m.activeLocalizer(), "gmcl");
}

TEST(LocalizationMonitor, RejectedHandOffWithTheGraphLocalizersReason) {
  LocalizationMonitor m;
  m.addReport(report("gmcl", 10.0, kTracking, true, "hand-off sent"));
  m.addReport(report("graph_localizer", 10.1, kInitializing, false, "hand-off received"));
  m.addReport(report("graph_localizer", 12.0, kLost, false, "lost", "lost: no match for the hand-off pose"));
  m.addReport(report("gmcl", 12.1, kInitializing, true, "hand-off rejected",
                     "graph_localizer LOST: no match for the hand-off pose; relocalizing"));
  const auto events = m.eventRows();
  EXPECT_EQ(events[0].what, "hand-off rejected");
  EXPECT_EQ(events[0].reason, "graph_localizer LOST: no match for the hand-off pose; relocalizing");
}

TEST(LocalizationMonitor, ALatchedMessageReceivedAgainIsListedOnce) {
  LocalizationMonitor m;
  const StatusReport lost = report("graph_localizer", 40.0, kLost, false, "lost", "lost: why");
  m.addReport(lost);
  m.addReport(lost);  // the latched status again (rviz resubscribing)
  EXPECT_EQ(m.eventRows().size(), 1u);
  m.addReport(report("graph_localizer", 45.0, kLost, false, "lost", "lost: why"));  // a new loss: listed
  EXPECT_EQ(m.eventRows().size(), 2u);
}

TEST(LocalizationMonitor, KeepsTheLastEventsOnly) {
  LocalizationMonitor m(3);
  for (int i = 0; i < 10; ++i) m.addOperatorEvent(i, "global localization", std::to_string(i));
  const auto events = m.eventRows();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].reason, "9");
  EXPECT_EQ(events[2].reason, "7");
  EXPECT_EQ(events[0].source, "operator");
}

TEST(LocalizationMonitor, UncertaintyIsThe95PercentRegionOfTheActivePose) {
  LocalizationMonitor m;
  EXPECT_FALSE(m.activeUncertainty().valid);
  // Principal axes 0.2 m and 0.1 m (1 sigma), the major one at 30 deg; heading sigma 0.1 rad.
  const double a = 30.0 * M_PI / 180.0, l1 = 0.04, l2 = 0.01;
  const double xx = l1 * std::cos(a) * std::cos(a) + l2 * std::sin(a) * std::sin(a);
  const double yy = l1 * std::sin(a) * std::sin(a) + l2 * std::cos(a) * std::cos(a);
  const double xy = (l1 - l2) * std::sin(a) * std::cos(a);
  StatusReport graph = withCovariance(report("graph_localizer", 1.0, kTracking, true), xx, xy, yy, 0.01);
  graph.x = 3.0, graph.y = 4.0, graph.yaw = 1.0;
  m.addReport(graph);
  // The dormant GMCL's (stale) pose is not the one drawn.
  m.addReport(withCovariance(report("gmcl", 1.1, kDormant, false), 4.0, 0.0, 4.0, 1.0));
  const UncertaintyRegion u = m.activeUncertainty();
  ASSERT_TRUE(u.valid);
  EXPECT_EQ(u.localizer, "graph_localizer");
  EXPECT_DOUBLE_EQ(u.x, 3.0);
  EXPECT_DOUBLE_EQ(u.yaw, 1.0);
  // chi^2 with 2 degrees of freedom at 95 %: 5.991; one normal variable: 1.96.
  EXPECT_NEAR(u.major, std::sqrt(5.991465 * l1), 1e-6);
  EXPECT_NEAR(u.minor, std::sqrt(5.991465 * l2), 1e-6);
  EXPECT_NEAR(u.angle, a, 1e-9);
  EXPECT_NEAR(u.yaw_half_width, 1.959964 * 0.1, 1e-6);
}

TEST(LocalizationMonitor, NoActiveLocalizerNoUncertaintyDrawn) {
  LocalizationMonitor m;
  m.addReport(withCovariance(report("graph_localizer", 1.0, kLost, false), 0.01, 0.0, 0.01, 0.01));
  EXPECT_FALSE(m.activeUncertainty().valid);
  EXPECT_EQ(m.activeSummary(2.0), "map -> odom: nobody publishes it");
}

TEST(LocalizationMonitor, OverlayTextHasOneLinePerLocalizerTheStoreyAndTheLastEvent) {
  LocalizationMonitor m;
  handOff(&m);
  m.setStorey("erdgeschoss");
  const std::string text = m.overlayText(30.0);
  EXPECT_EQ(text,
            "map -> odom: graph_localizer, since t=20.8 s (9 s)\n"
            "storey: erdgeschoss\n"
            "gmcl: dormant, score 0.78\n"
            "graph_localizer: tracking, score 0.83, lines 0.95, 1 sigma 0.020 m / 0.030 m / 0.50 deg\n"
            "last event: t=20.8 s map -> odom graph_localizer took over (from gmcl)");
}

TEST(LocalizationMonitor, FormatsWallClockStampsAsTimeOfDay) {
  const std::string t = formatStamp(1.7e9 + 0.5);
  ASSERT_EQ(t.size(), 8u);  // HH:MM:SS in the local time zone
  EXPECT_EQ(t[2], ':');
  EXPECT_EQ(t[5], ':');
  EXPECT_EQ(formatStamp(0.0), "-");
  EXPECT_EQ(formatDuration(7200.0 + 600.0), "2 h 10 min");
}

}  // namespace
}  // namespace graph_localizer
