#include "gmcl_handoff/handoff_monitor.h"

#include <cstdio>

namespace gmcl_handoff {

void HandoffMonitor::onFilterReset() {
  phase_ = Phase::kLocalizing;
  armed_ = true;  // the particles were spread (globally, or around a given pose)
  converged_ = false;
  sent_in_episode_ = false;
  updates_ = 0;
  retry_after_ = -1e300;
}

bool HandoffMonitor::onEstimate(double now, const mrpt::math::CMatrixDouble33& cov, double match_score,
                                const PlaceSummary& places) {
  ++updates_;
  places_ = places;
  match_score_ = match_score;
  const double t = config_.cov_threshold;
  converged_ = cov(0, 0) < t && cov(1, 1) < t && cov(2, 2) < t;
  if (!config_.enabled || phase_ != Phase::kLocalizing) return false;
  if (!armed_ || !converged_ || updates_ < config_.min_updates || now < retry_after_) return false;
  if (match_score < config_.min_match_score) return false;
  if (places.tracked && !(places.count == 1 && places.at_best)) return false;  // another place still explains the scans
  phase_ = Phase::kAwaitingConfirmation;
  peer_aligning_ = false;
  sent_time_ = now;
  sent_in_episode_ = true;
  ++sent_total_;
  return true;
}

void HandoffMonitor::onTime(double now) {
  if (phase_ != Phase::kAwaitingConfirmation) return;
  if (now < sent_time_) sent_time_ = now;  // the clock went back (a bag restarted)
  if (now - sent_time_ > config_.timeout) {
    phase_ = Phase::kLocalizing;
    retry_after_ = now + config_.retry_interval;
    ++timeouts_;
  }
}

HandoffMonitor::Reaction HandoffMonitor::onPeerStatus(double now, LocalizerState state, bool publishing_tf) {
  peer_publishing_tf_ = publishing_tf;
  const LocalizerState previous = peer_state_;
  peer_state_ = state;
  peer_seen_ = true;
  // Woken because the graph localizer lost track, which it then regained by itself before any hand-off:
  // back to sleep (its pose is the tracked one; a relocalization in progress could only be worse or equal).
  if (woken_ && phase_ == Phase::kLocalizing && !sent_in_episode_ && state == LocalizerState::kTracking &&
      previous == LocalizerState::kLost) {
    phase_ = Phase::kDormant;
    woken_ = false;
    return Reaction::kGoDormant;
  }
  // Only LOST after the graph localizer started aligning this hand-off (INITIALIZING) rejects it; a LOST
  // republished before it even saw the hand-off does not.
  if (phase_ == Phase::kAwaitingConfirmation && state == LocalizerState::kInitializing) peer_aligning_ = true;
  if (state == LocalizerState::kTracking && phase_ != Phase::kDormant && sent_in_episode_) {
    phase_ = Phase::kDormant;
    woken_ = false;
    return Reaction::kGoDormant;
  }
  if (phase_ == Phase::kDormant && (state == LocalizerState::kLost || state == LocalizerState::kIdle)) {
    onFilterReset();
    woken_ = state == LocalizerState::kLost;
    return Reaction::kWakeUp;
  }
  if (phase_ == Phase::kAwaitingConfirmation && state == LocalizerState::kLost && peer_aligning_) {
    onFilterReset();  // the graph localizer could not align the hand-off: relocalize, then hand off anew
    retry_after_ = now + config_.retry_interval;
    return Reaction::kRejected;
  }
  return Reaction::kNone;
}

LocalizerState HandoffMonitor::ownState(bool filter_running) const {
  if (phase_ == Phase::kDormant) return LocalizerState::kDormant;
  if (!filter_running) return LocalizerState::kIdle;
  return converged_ ? LocalizerState::kTracking : LocalizerState::kInitializing;
}

std::string HandoffMonitor::describe() const {
  switch (phase_) {
    case Phase::kDormant:
      return "dormant: the graph localizer is tracking";
    case Phase::kAwaitingConfirmation:
      return "hand-off sent, waiting for graph_localizer TRACKING";
    case Phase::kLocalizing:
      break;
  }
  if (peer_publishing_tf_) return "localizing; the graph localizer publishes map -> odom";
  if (!config_.enabled) return "localizing (hand-off disabled)";
  if (converged_ && sent_in_episode_) return "converged; hand-off unconfirmed, retrying";
  if (armed_ && places_.tracked && places_.count > 1) {
    char m[160];
    std::snprintf(m, sizeof m, "localizing: %zu places still explain the scans (the best leads by %.1f in log-likelihood)",
                  places_.count, places_.log_ratio);
    return m;
  }
  if (armed_ && places_.tracked && places_.count == 1 && !places_.at_best)
    return "localizing: one place is left, the particles are not at it yet";
  if (converged_ && armed_ && match_score_ < config_.min_match_score)
    return "converged; waiting for the map to explain more of the scan";
  if (converged_) return "converged";
  return armed_ ? "localizing: waiting for the covariance to fall below the hand-off threshold" : "localizing";
}

}  // namespace gmcl_handoff
