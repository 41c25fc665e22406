// The distinct places that still explain the scans since the filter's last (re)initialization: what the
// hand-off gate asks before it lets a pose go ("is there one hypothesis left?").
//
// A particle set is a poor witness of its own alternatives: resampling drifts between modes that explain
// the scans equally well (a mirror-image wing), and a mode, once its particles are gone, is gone; the
// surviving cluster's small covariance then says nothing about the place that was dropped. The tracker
// keeps every place the particles have found as a hypothesis of its own, carried along by the odometry and
// re-fitted to each scan by a local search (the best pose of the scan's likelihood near it), and adds up
// each place's log-likelihood over the scans (its evidence). A place whose evidence trails the best one
// by more than `log_ratio` has been told apart by the scans and is dropped; places are never dropped
// because particles left them. Sampling luck does not enter: where two places see the same walls their
// fitted likelihoods are the same, so their evidence stays level until the scans differ.
#pragma once

#include <mrpt/math/TPose2D.h>

#include <deque>
#include <functional>
#include <limits>
#include <vector>

#include "gmcl_handoff/gmcl_config.h"

namespace gmcl_handoff {

// What the tracker says about the filter's estimate after an update (GmclEstimate::places), for the gate.
struct PlaceSummary {
  bool tracked = false;   // place tracking is on; without it the gate is the covariance's alone
  size_t count = 0;       // distinct places that still explain the scans
  bool at_best = false;   // the estimate lies at the best place
  double log_ratio = std::numeric_limits<double>::infinity();  // best place's evidence over the second's
  int refuted = 0;        // places told apart since the (re)initialization
};

// One place: a pose hypothesis the scans have not ruled out.
struct Place {
  mrpt::math::TPose2D pose;  // base_link in the map, fitted to the last scan
  double evidence = 0.0;     // summed log-likelihood since the place was found, relative to the best place (<= 0)
  double last_log_likelihood = 0.0;  // of the last scan at `pose`
  int updates = 0;           // scans it was fitted to
  bool in_particles = false; // a mode of the particle set lies at it (this update)
  // Its fitted poses and their log-likelihoods over the last place_history + 1 updates, newest last.
  std::deque<std::pair<mrpt::math::TPose2D, double>> trail;
};

class PlaceTracker {
 public:
  using LogLikelihood = std::function<double(const mrpt::math::TPose2D&)>;
  // The log-likelihood of the scan `updates_back` (1, 2, ...) updates before this one.
  using PastLogLikelihood = std::function<double(size_t updates_back, const mrpt::math::TPose2D&)>;

  explicit PlaceTracker(const PlaceConfig& config) : config_(config) {}

  // A (re)initialization of the filter: no places until the next update finds them in the particles.
  void reset();

  // One filter update. `delta`: the odometry increment since the previous update (base_link frame);
  // `poses` / `log_weights`: the particle set after its correction; `log_likelihood`: the scan's
  // (tempered) log-likelihood at a base_link pose, the one the particles were weighted with;
  // `past_log_likelihood`: the same for the `past_available` scans before (since the reset, at most
  // place_history). Returns the number of likelihood evaluations it made.
  size_t update(const mrpt::math::TPose2D& delta, const std::vector<mrpt::math::TPose2D>& poses,
                const std::vector<double>& log_weights, const LogLikelihood& log_likelihood,
                const PastLogLikelihood& past_log_likelihood = {}, size_t past_available = 0);

  // Best first.
  const std::vector<Place>& places() const { return places_; }
  size_t size() const { return places_.size(); }
  // Evidence of the best place over the second best (infinity with one place or none).
  double logRatio() const;
  // Index of the place within the separation of `pose`, or -1.
  int placeAt(const mrpt::math::TPose2D& pose) const;
  // Places dropped (told apart by the scans) since the reset.
  int refuted() const { return refuted_; }

  // Whether two poses are one place (closer than the separation in position and heading).
  bool samePlace(const mrpt::math::TPose2D& a, const mrpt::math::TPose2D& b) const;

 private:
  // Local search for the best-fitting pose near `pose` (pattern search, halving its steps); returns the
  // log-likelihood there and moves `pose` to it.
  double fit(mrpt::math::TPose2D* pose, double log_likelihood_at_pose, const LogLikelihood& log_likelihood,
             size_t* evaluations) const;

  PlaceConfig config_;
  std::vector<Place> places_;
  std::vector<Place> refuted_places_;  // carried along by the odometry, evidence as when they were dropped
  bool fresh_ = true;  // the next update is the first since the reset
  int refuted_ = 0;
};

}  // namespace gmcl_handoff
