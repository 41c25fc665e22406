// GMCL (Alshikh Khalil & Hatem 2021) on MRPT 2.5: MRPT's KLD particle filter, likelihood field and
// odometry motion model, plus what GMCL adds over AMCL (SER spread and injection, optimal filter,
// intelligent filter). ROS-free: the nodelet feeds it scans and odometry poses.
#pragma once

#include <mrpt/bayes/CParticleFilter.h>
#include <mrpt/math/CMatrixFixed.h>
#include <mrpt/math/TPose2D.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "gmcl_handoff/beam_caster.h"
#include "gmcl_handoff/energy_map.h"
#include "gmcl_handoff/gmcl_config.h"
#include "gmcl_handoff/intelligent_filter.h"
#include "gmcl_handoff/place_tracker.h"
#include "gmcl_handoff/random_injection.h"
#include "gmcl_handoff/range_scan.h"

namespace mrpt::maps {
class COccupancyGridMap2D;
}

namespace gmcl_handoff {

namespace internal {
class GmclParticles;
}

// The filter's belief about base_link in the map frame after its last update.
struct GmclEstimate {
  bool valid = false;
  double stamp = 0.0;                 // scan time of the update [s]
  mrpt::math::TPose2D pose;           // weighted mean of the particles
  mrpt::math::CMatrixDouble33 cov;    // x, y, yaw covariance of the particle set [m², m·rad, rad²]
  size_t particles = 0;
  double match_score = 0.0;           // share of the used beams whose range agrees with the map at `pose`
  double consistency = 0.0;           // share of the used beams the map does not contradict at `pose`: not
                                      // reaching beyond a wall (unmapped furniture only shortens returns)
  PlaceSummary places;                // the places that still explain the scans, and whether `pose` is the best
};

// What one call of process() did.
struct UpdateReport {
  bool updated = false;         // a filter step ran on this scan
  std::string skipped;          // why the scan could not be used (empty when updated or merely not moved)
  bool spread = false;          // this scan (re)initialized the particles (global localization, wake-up)
  size_t ser_size = 0;          // (candidate, yaw) pairs in this scan's SER, when it was needed
  size_t injected = 0;          // particles replaced by recovery
  double injection_probability = 0.0;  // max(0, 1 - w_fast / w_slow) after this scan
  double log_mean_likelihood = 0.0;    // log of the weighted mean (tempered) scan likelihood
  size_t intelligent_moves = 0; // particles moved by the intelligent filter
  size_t likelihood_evaluations = 0;  // of the particles (motion samples, injection, intelligent moves)
  size_t place_evaluations = 0;       // of the place tracker's fits
  bool reseeded = false;        // the particles sat at a place the scans ruled out: redrawn at the one left
  double scan_energy = 0.0;
  double seconds = 0.0;         // wall time of the step
  double cpu_seconds = 0.0;     // CPU time of the calling thread in the step, less an energy map build's
  double energy_seconds = 0.0;  // wall time of the energy map build this scan needed (0: the map was there)
};

// Global localization and tracking with GMCL's self-adaptive particle filter on one occupancy grid.
class GmclFilter {
 public:
  enum class State {
    kUninitialized,  // no initial pose and no global localization yet
    kSpreadPending,  // the next usable scan spreads the particles (global localization or wake-up)
    kRunning,
  };

  explicit GmclFilter(const GmclConfig& config);
  ~GmclFilter();
  GmclFilter(const GmclFilter&) = delete;
  GmclFilter& operator=(const GmclFilter&) = delete;

  // Replaces the map. Throws std::invalid_argument naming the problem (empty grid, rotated origin).
  // The particles are kept; the energy map is rebuilt at the next scan.
  void setMap(const bim_map_server::OccupancyMap& map);
  bool hasMap() const { return static_cast<bool>(grid_); }
  // Free candidate positions of the energy map (0 before it is built or when the map has no free space).
  size_t candidateCount() const { return energy_ ? energy_->size() : 0; }

  // Gaussian particles around a pose (initial_pose_*, /initialpose).
  void initializeAround(const mrpt::math::TPose2D& pose, const mrpt::math::CMatrixDouble33& cov);
  // Global localization: the next usable scan spreads spread_particles over its SER (use_ser) or over the
  // map's free space (AMCL-like).
  void requestGlobalLocalization();
  // After the graph localizer lost track: the next scan spreads a global localization plus
  // wake_local_fraction x spread_particles around the last good pose, so both a slip and a kidnapping recover.
  void requestRelocalization(const mrpt::math::TPose2D& last_good);

  // One scan with the odometry pose (odom -> base_link) at its time. Runs a filter step when the robot
  // moved update_min_d / update_min_a since the last step, when a spread is pending, or when `force`
  // (request_nomotion_update).
  UpdateReport process(const mrpt::math::TPose2D& odom, const RangeScan& scan, bool force = false);

  // The tempered log-likelihood of `scan` with base_link at `pose` under the configured laser model (what a
  // particle there is weighted by); -inf without a map or a usable beam. For diagnostics and tests.
  double scanLogLikelihood(const RangeScan& scan, const mrpt::math::TPose2D& pose);

  State state() const { return state_; }
  const GmclEstimate& estimate() const { return estimate_; }
  std::vector<mrpt::math::TPose2D> particlePoses() const;
  std::vector<double> particleLogWeights() const;
  // The SER of the last scan that needed one, and the energy map it indexes (null before the first scan).
  const SimilarEnergyRegion& lastSer() const { return last_ser_; }
  // The places that still explain the scans since the last (re)initialization (best first).
  const PlaceTracker& places() const { return places_; }
  const EnergyMap* energyMap() const { return energy_.get(); }
  const GmclConfig& config() const { return config_; }
  bool isFree(double x, double y) const;

 private:
  void ensureEnergyMap(const RangeScan& scan, const RangeLimits& limits, UpdateReport* report);
  const SimilarEnergyRegion& serFor(const RangeScan& scan, const RangeLimits& limits, UpdateReport* report);
  // n base_link poses from the SER (use_ser) or uniform over the free cells; empty without free space.
  std::vector<mrpt::math::TPose2D> drawGlobalPoses(size_t n, const RangeScan& scan, const RangeLimits& limits,
                                                   UpdateReport* report);
  bool spread(const RangeScan& scan, const RangeLimits& limits, UpdateReport* report);
  // A scan made ready for the likelihood: MRPT's observation (likelihood field) and the beam model's beams
  // with the parts of their likelihood that do not depend on the pose.
  struct Beam2D {
    double cos_a, sin_a;  // direction in base_link
    double range;
    double p_short, log_short;  // z_rand / r_max + the short-reading part at this range, and its log
  };
  struct PreparedScan {
    mrpt::obs::CObservation2DRangeScan::Ptr obs;
    std::vector<Beam2D> beams;
    double p_rand = 0.0, log_rand = 0.0;  // z_rand / r_max and its log
    mrpt::math::TPose2D mount;            // the laser's position in base_link (its yaw is folded into the angles)
    double range_max = 10.0;
  };
  PreparedScan prepare(const mrpt::obs::CObservation2DRangeScan::Ptr& obs) const;
  // The tempered log-likelihood of `scan` at `pose` under the configured laser model.
  double logLikelihood(const PreparedScan& scan, const mrpt::math::TPose2D& pose, UpdateReport* report) const;
  // The beam model (LaserModel::kBeam), not yet tempered.
  double beamLogLikelihood(const PreparedScan& scan, const mrpt::math::TPose2D& pose) const;
  void step(const mrpt::math::TPose2D& delta, const RangeScan& scan, const RangeLimits& limits, UpdateReport* report);
  void updateEstimate(const RangeScan& scan, const RangeLimits& limits);
  // After an update: when one place is left and the particles are not at it, redraws them around it.
  bool followPlaces(UpdateReport* report);
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motionOptions() const;

  GmclConfig config_;
  mrpt::bayes::CParticleFilter pf_;
  std::unique_ptr<internal::GmclParticles> particles_;
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid_;
  double grid_offset_x_ = 0.0, grid_offset_y_ = 0.0;  // the map's origin minus MRPT's (setMap)
  bim_map_server::OccupancyMap map_;
  std::unique_ptr<ogm2pgbm::RayCaster> caster_;  // over map_
  std::unique_ptr<BeamCaster> beam_caster_;      // over map_, for the beam model
  std::unique_ptr<EnergyMap> energy_;
  RandomInjection injection_;
  IntelligentFilter intelligent_;
  PlaceTracker places_;
  std::mt19937_64 rng_;

  State state_ = State::kUninitialized;
  bool relocalize_ = false;
  mrpt::math::TPose2D last_good_;
  mrpt::math::TPose2D last_odom_;
  bool have_odom_ = false;
  GmclEstimate estimate_;
  SimilarEnergyRegion last_ser_;
  double last_ser_stamp_ = -1.0;
  double last_scan_energy_ = 0.0;
  PreparedScan current_;                   // the scan of this update
  std::deque<PreparedScan> past_scans_;    // the scans of the last place_history updates, newest first
};

}  // namespace gmcl_handoff
