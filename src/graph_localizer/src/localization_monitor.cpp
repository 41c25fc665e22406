#include "graph_localizer/localization_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace graph_localizer {

namespace {

constexpr double kChi2TwoDof95 = 5.991464547107979;  // P(chi^2_2 <= x) = 0.95: the 95 % ellipse in the plane
constexpr double kNormal95 = 1.959963984540054;      // two-sided 95 % of one normal variable
constexpr uint8_t kDormantState = 4;                   // LocalizationStatus::DORMANT

std::string format(const char* fmt, double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, value);
  return buf;
}

bool hasCovariance(const StatusReport& r) {
  return std::any_of(r.covariance.begin(), r.covariance.end(), [](double c) { return c != 0.0; });
}

std::string sigma(double variance, double scale, const char* fmt) {
  if (!std::isfinite(variance) || variance < 0.0) return "-";
  return format(fmt, scale * std::sqrt(variance));
}

// The reason of an event: the report's message, without a leading "<event>: " that repeats the event.
std::string reasonOf(const StatusReport& r) {
  const std::string prefix = r.event + ": ";
  if (r.message.compare(0, prefix.size(), prefix) == 0) return r.message.substr(prefix.size());
  return r.message == r.event ? std::string() : r.message;
}

std::string shortName(const std::string& localizer) { return localizer.empty() ? "?" : localizer; }

}  // namespace

const char* stateName(uint8_t state) {
  static const char* const kNames[] = {"idle", "initializing", "tracking", "lost", "dormant"};
  return state < 5 ? kNames[state] : "?";
}

std::string formatStamp(double stamp) {
  if (!(stamp > 0.0)) return "-";
  if (stamp < 1e9) return format("t=%.1f s", stamp);  // simulated time (a bag's clock starts near 0)
  const std::time_t t = static_cast<std::time_t>(stamp);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof(buf), "%H:%M:%S", &tm);
  return buf;
}

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "-";
  const long s = static_cast<long>(std::floor(seconds));
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof(buf), "%ld s", s);
  else if (s < 3600) std::snprintf(buf, sizeof(buf), "%ld min %02ld s", s / 60, s % 60);
  else std::snprintf(buf, sizeof(buf), "%ld h %02ld min", s / 3600, (s % 3600) / 60);
  return buf;
}

void LocalizationMonitor::addReport(const StatusReport& report) {
  const std::string& who = report.localizer;
  auto previous = last_.find(who);
  if (previous == last_.end()) order_.push_back(who);
  const bool was_publishing = previous != last_.end() && previous->second.publishing_tf;
  if (report.publishing_tf && !was_publishing) seen_publishing_since_[who] = report.stamp;
  // The same event again (a latched message received once more, a republished status): listed once.
  const bool repeated = previous != last_.end() && previous->second.event == report.event &&
                        previous->second.stamp == report.stamp && previous->second.message == report.message;
  if (!report.event.empty() && !repeated) addEvent(report.stamp, shortName(who), report.event, reasonOf(report));
  last_[who] = report;
  any_report_ = true;

  const std::string active = activeLocalizer();
  if (active != last_active_) {
    if (!active.empty()) {
      addEvent(report.stamp, "map -> odom", active + " took over",
               last_publisher_.empty() || last_publisher_ == active ? std::string() : "from " + last_publisher_);
      last_publisher_ = active;
    } else if (last_[last_active_].state != kDormantState) {
      // (Going dormant is the hand-over itself: the other one takes over at its next scan.)
      addEvent(report.stamp, "map -> odom", "nobody publishes",
               last_active_ + " stopped: " + stateName(last_[last_active_].state));
    }
    last_active_ = active;
  }
}

void LocalizationMonitor::addOperatorEvent(double stamp, const std::string& what, const std::string& reason) {
  addEvent(stamp, "operator", what, reason);
}

void LocalizationMonitor::addEvent(double stamp, const std::string& source, const std::string& what,
                                   const std::string& reason) {
  events_.push_front({formatStamp(stamp), source, what, reason});
  while (events_.size() > max_events_) events_.pop_back();
}

std::string LocalizationMonitor::activeLocalizer() const {
  // Exactly one should publish; if a transition briefly shows two, the more recent report's word counts.
  const StatusReport* best = nullptr;
  for (const auto& name : order_) {
    const StatusReport& r = last_.at(name);
    if (r.publishing_tf && (!best || r.stamp > best->stamp)) best = &r;
  }
  return best ? best->localizer : std::string();
}

std::string LocalizationMonitor::activeSummary(double now) const {
  if (!any_report_) return "no localizer status received yet";
  const std::string active = activeLocalizer();
  if (active.empty()) return "map -> odom: nobody publishes it";
  const StatusReport& r = last_.at(active);
  double since = r.publishing_tf_since;
  std::string qualifier;
  if (!(since > 0.0)) {
    since = seen_publishing_since_.at(active);
    qualifier = "seen ";  // the publisher does not say; the panel saw it start (or it was already on)
  }
  std::string text = "map -> odom: " + active + ", " + qualifier + "since " + formatStamp(since);
  if (now >= since) text += " (" + formatDuration(now - since) + ")";
  return text;
}

std::vector<LocalizerRow> LocalizationMonitor::localizerRows() const {
  std::vector<LocalizerRow> rows;
  const std::string active = activeLocalizer();
  for (const auto& name : order_) {
    const StatusReport& r = last_.at(name);
    LocalizerRow row;
    row.localizer = shortName(name);
    row.state = stateName(r.state);
    row.score = format("%.2f", r.match_score);
    row.line_agreement = std::isfinite(r.line_agreement) ? format("%.2f", r.line_agreement) : "-";
    if (hasCovariance(r)) {
      row.sigma_x = sigma(r.covariance[0], 1.0, "%.3f m");
      row.sigma_y = sigma(r.covariance[4], 1.0, "%.3f m");
      row.sigma_yaw = sigma(r.covariance[8], 180.0 / M_PI, "%.2f deg");
    } else {
      row.sigma_x = row.sigma_y = row.sigma_yaw = "-";
    }
    row.message = r.message;
    row.active = name == active;
    rows.push_back(row);
  }
  return rows;
}

std::vector<EventRow> LocalizationMonitor::eventRows() const { return {events_.begin(), events_.end()}; }

std::string LocalizationMonitor::overlayText(double now) const {
  std::string text = activeSummary(now);
  if (!storey_.empty()) text += "\nstorey: " + storey_;
  for (const LocalizerRow& row : localizerRows()) {
    text += "\n" + row.localizer + ": " + row.state + ", score " + row.score;
    if (row.line_agreement != "-") text += ", lines " + row.line_agreement;
    if (row.sigma_x != "-") text += ", 1 sigma " + row.sigma_x + " / " + row.sigma_y + " / " + row.sigma_yaw;
  }
  if (!events_.empty()) {
    const EventRow& e = events_.front();
    text += "\nlast event: " + e.time + " " + e.source + " " + e.what + (e.reason.empty() ? "" : " (" + e.reason + ")");
  }
  return text;
}

UncertaintyRegion LocalizationMonitor::activeUncertainty() const {
  UncertaintyRegion u;
  const std::string active = activeLocalizer();
  if (active.empty()) return u;
  const StatusReport& r = last_.at(active);
  if (!hasCovariance(r)) return u;
  const double a = r.covariance[0], b = r.covariance[1], d = r.covariance[4], yaw_var = r.covariance[8];
  if (!std::isfinite(a + b + d + yaw_var) || a < 0.0 || d < 0.0 || yaw_var < 0.0) return u;
  // Eigenvalues of the symmetric 2 x 2 position block [a b; b d].
  const double mean = 0.5 * (a + d), radius = std::hypot(0.5 * (a - d), b);
  const double l1 = mean + radius, l2 = std::max(0.0, mean - radius);
  u.valid = true;
  u.localizer = active;
  u.x = r.x, u.y = r.y, u.yaw = r.yaw;
  u.major = std::sqrt(kChi2TwoDof95 * l1);
  u.minor = std::sqrt(kChi2TwoDof95 * l2);
  u.angle = 0.5 * std::atan2(2.0 * b, a - d);
  u.yaw_half_width = std::min(M_PI, kNormal95 * std::sqrt(yaw_var));
  return u;
}

}  // namespace graph_localizer
