// GMCL's side of the hand-off protocol with the graph localizer (graph_localizer/LocalizationStatus):
// when to send the pose, when to go dormant, when to wake up, and whether GMCL may publish map -> odom.
#pragma once

#include <mrpt/math/CMatrixFixed.h>

#include <cstdint>
#include <string>

#include "gmcl_handoff/gmcl_config.h"
#include "gmcl_handoff/place_tracker.h"

namespace gmcl_handoff {

// The states of graph_localizer/LocalizationStatus (same values as the message's constants).
enum class LocalizerState : uint8_t { kIdle = 0, kInitializing = 1, kTracking = 2, kLost = 3, kDormant = 4 };

// Protocol, per episode (an episode starts with every (re)initialization of the filter):
//  1. Armed by the (re)initialization that spread the particles; once the filter has run min_updates
//     updates since, and cov[0], cov[7] and cov[35] all lie below cov_threshold and the map explains at
//     least min_match_score of the beams at the estimate, and (with place tracking) one place is left of
//     those that explained the scans since the (re)initialization and the estimate lies at it, the
//     estimate is handed off (handoff/pose) and the monitor awaits confirmation. A small covariance alone
//     is no evidence that a look-alike place (the mirror-image wing) is ruled out: the particles may just
//     have left it. (A distinctive first view can collapse the spread in one update, so arming does not
//     wait for a large covariance to be seen, unlike the original offline script.)
//  2. The graph localizer reporting TRACKING after a hand-off confirms it: GMCL goes dormant (no scans,
//     no map -> odom). No confirmation within `timeout`: GMCL keeps localizing and hands off again once
//     `retry_interval` has passed (a late TRACKING still confirms).
//     INITIALIZING then LOST instead of TRACKING after a hand-off means the graph localizer could not
//     align it: the estimate is suspect, so GMCL relocalizes (a new episode) rather than resend it.
//  3. While dormant, the graph localizer reporting LOST (or IDLE: it restarted) wakes GMCL up: a new
//     episode, relocalizing from the graph localizer's last pose and the SER. If the graph localizer reports
//     TRACKING again (it recovered by itself) before GMCL handed off anew, GMCL goes back to sleep.
// GMCL publishes map -> odom whenever it is not dormant and the graph localizer says it is not
// publishing, so exactly one of them does; while a hand-off awaits confirmation, GMCL's map -> odom is
// frozen at the handed-off estimate, so the graph localizer takes over without a jump (not frozen while
// no graph localizer has ever reported: GMCL alone keeps correcting).
class HandoffMonitor {
 public:
  enum class Phase { kLocalizing, kAwaitingConfirmation, kDormant };
  enum class Reaction { kNone, kGoDormant, kWakeUp, kRejected };

  explicit HandoffMonitor(const HandoffConfig& config) : config_(config) {}

  // The filter was (re)initialized (global localization, initial pose, wake-up): a new, armed episode.
  // Leaves the dormant phase if GMCL was dormant (e.g. global_localization called by a user).
  void onFilterReset();

  // After each filter update at `now` [s] with the particle covariance (x, y, yaw), the estimate's match
  // score and what the place tracker says (untracked: the covariance alone decides). True when this
  // estimate is to be handed off now.
  bool onEstimate(double now, const mrpt::math::CMatrixDouble33& cov, double match_score = 1.0,
                  const PlaceSummary& places = {});

  // The clock advanced (each scan): expires an unconfirmed hand-off.
  void onTime(double now);

  // The graph localizer's status.
  Reaction onPeerStatus(double now, LocalizerState state, bool publishing_tf);

  Phase phase() const { return phase_; }
  bool publishesTf() const { return phase_ != Phase::kDormant && !peer_publishing_tf_; }
  bool processesScans() const { return phase_ != Phase::kDormant; }
  // Frozen only while a graph localizer is there to take over (it has published a status).
  bool tfFrozen() const { return phase_ == Phase::kAwaitingConfirmation && peer_seen_; }
  bool converged() const { return converged_; }
  int handoffsSent() const { return sent_total_; }
  bool handedOffInEpisode() const { return sent_in_episode_; }  // a hand-off was sent since the last reset
  int timeouts() const { return timeouts_; }
  // The place tracker's verdict at the last estimate.
  const PlaceSummary& places() const { return places_; }

  // GMCL's own status for gmcl/status, and a line saying what it waits for.
  LocalizerState ownState(bool filter_running) const;
  std::string describe() const;

 private:
  HandoffConfig config_;
  Phase phase_ = Phase::kLocalizing;
  bool armed_ = false;  // a (re)initialization happened in this episode
  bool converged_ = false;
  bool sent_in_episode_ = false;
  int updates_ = 0;
  double sent_time_ = 0.0;
  double retry_after_ = -1e300;
  bool peer_publishing_tf_ = false;
  bool peer_seen_ = false;      // a graph localizer status arrived at all
  bool peer_aligning_ = false;  // the graph localizer reported INITIALIZING since the last hand-off
  LocalizerState peer_state_ = LocalizerState::kIdle;
  bool woken_ = false;          // awake because the graph localizer reported LOST (not yet handed off again)
  int sent_total_ = 0;
  int timeouts_ = 0;
  PlaceSummary places_;
  double match_score_ = 0.0;
};

}  // namespace gmcl_handoff
