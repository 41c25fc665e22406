// What an operator watches: the status reports of the two localizers (graph_localizer/status, gmcl/status)
// folded into the rows the rviz panel and the 3D view's status text show: who publishes map -> odom and since
// when, each localizer's state, score, line agreement and 1-sigma extent, the storey, and the last events with
// their reasons. ROS-free and Qt-free (the panel converts the messages and draws the rows).
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace graph_localizer {

// One graph_localizer/LocalizationStatus message, without ROS.
struct StatusReport {
  std::string localizer;  // "graph_localizer", "gmcl"
  double stamp = 0.0;     // [s] ROS time (sim time on a bag)
  uint8_t state = 0;      // the message's IDLE .. DORMANT
  bool publishing_tf = false;
  double publishing_tf_since = 0.0;  // [s] when publishing_tf last became true; 0: not said
  double match_score = 0.0;
  double line_agreement = std::numeric_limits<double>::quiet_NaN();  // NaN: the localizer matches no lines
  double x = 0.0, y = 0.0, yaw = 0.0;  // base_link in the map frame
  std::array<double, 9> covariance{};  // (x, y, yaw) row-major; all zero: none published
  std::string event;                   // what happened with this report, empty if nothing
  std::string message;                 // why / what is being waited for
};

// A localizer as the panel's table shows it (text cells; "-" where there is nothing to show).
struct LocalizerRow {
  std::string localizer, state, score, line_agreement, sigma_x, sigma_y, sigma_yaw, message;
  bool active = false;  // publishes map -> odom
};

// One event, newest first in eventRows().
struct EventRow {
  std::string time, source, what, reason;
};

// The 95 % region of the active localizer's pose, for drawing.
struct UncertaintyRegion {
  bool valid = false;
  std::string localizer;
  double x = 0.0, y = 0.0, yaw = 0.0;
  double major = 0.0, minor = 0.0, angle = 0.0;  // [m] semi-axes of the 95 % position ellipse, [rad] of the major axis
  double yaw_half_width = 0.0;                   // [rad] 95 % of the heading: 1.96 sigma_yaw
};

const char* stateName(uint8_t state);  // "idle", "initializing", "tracking", "lost", "dormant", "?"
// A stamp as a person reads it: the wall-clock time (HH:MM:SS, local) for wall-clock stamps, "t=12.3 s" for
// the small stamps of simulated time.
std::string formatStamp(double stamp);
std::string formatDuration(double seconds);  // "45 s", "3 min 05 s", "2 h 10 min"

class LocalizationMonitor {
 public:
  explicit LocalizationMonitor(size_t max_events = 8) : max_events_(max_events) {}

  // A status message of either localizer. Its event (if any) is listed once, also when a latched message is
  // received again; who publishes map -> odom changing is listed as an event of its own.
  void addReport(const StatusReport& report);
  // The storey the map server serves (/storey).
  void setStorey(const std::string& storey) { storey_ = storey; }
  const std::string& storey() const { return storey_; }
  // Something the operator did from the panel (a service call) and its outcome.
  void addOperatorEvent(double stamp, const std::string& what, const std::string& reason);

  // The localizer that publishes map -> odom now ("" when none does) and, in words, since when.
  std::string activeLocalizer() const;
  std::string activeSummary(double now) const;
  // One row per localizer heard from, in the order first heard.
  std::vector<LocalizerRow> localizerRows() const;
  std::vector<EventRow> eventRows() const;
  // The 3D view's status text: who publishes map -> odom, each localizer's line, the storey, the last event.
  std::string overlayText(double now) const;
  // The active localizer's pose and its 95 % regions (invalid without an active localizer or a covariance).
  UncertaintyRegion activeUncertainty() const;

 private:
  void addEvent(double stamp, const std::string& source, const std::string& what, const std::string& reason);

  size_t max_events_;
  std::vector<std::string> order_;  // localizers, first heard first
  std::map<std::string, StatusReport> last_;
  std::map<std::string, double> seen_publishing_since_;  // when this monitor saw publishing_tf become true
  std::deque<EventRow> events_;                           // newest first
  std::string storey_;
  std::string last_active_;     // who published map -> odom at the last report ("" nobody)
  std::string last_publisher_;  // the last one who did
  bool any_report_ = false;
};

}  // namespace graph_localizer
