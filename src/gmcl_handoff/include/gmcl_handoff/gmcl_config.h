// Every parameter of the GMCL filter and its hand-off, with its default: the one place they are defined.
// The nodelet reads the ROS parameter of the same name into each field (README.md lists them as a table).
#pragma once

#include <cmath>
#include <cstdint>

namespace gmcl_handoff {

// Odometry motion model (AMCL's odom_model_type), both from MRPT's CActionRobotMovement2D.
enum class OdomModel {
  kDiff,  // "diff": rotate-translate-rotate (MRPT's Thrun model, Probabilistic Robotics 5.4)
  kOmni,  // "omni": Gaussian on (x, y, yaw) of the increment (MRPT's Gaussian model)
};

// Laser observation model (AMCL's laser_model_type).
enum class LaserModel {
  kLikelihoodField,  // "likelihood_field": MRPT's likelihood field (Thrun): beam end points near a wall score
  kBeam,             // "beam": ray cast per beam with AMCL's beam-model terms: a return short of the expected
                     // wall (furniture, people) is explained by z_short, one far beyond it (through a wall) only
                     // by z_rand. Robust where unmapped furniture hides the BIM's walls.
};

// GMCL's energy map: the map side of the similar energy regions (SER), built once per map.
struct EnergyMapConfig {
  double cell_spacing = 0.2;   // energy_cell_spacing [m]: candidate laser positions on this lattice (GMCL: 0.2)
  int directions = 72;         // energy_directions: rays cast per candidate = yaw resolution (72 -> 5 deg)
  double min_clearance = 0.2;  // energy_min_clearance [m]: candidates nearer a wall or unknown space are skipped
  int threads = 0;             // energy_threads: build threads, 0 = all cores
};

// The distinct places that still explain the scans (place_tracker.h): the hand-off waits until one is left.
struct PlaceConfig {
  bool enabled = true;          // place_tracking: track the places; false: the hand-off gate is the covariance's alone
  double log_ratio = 15.0;      // place_log_ratio: a place whose summed (tempered) scan log-likelihood trails the
                                // best place's by more than this is told apart and dropped (the scans are e^15
                                // times likelier at the best place; two places that see the same walls part by
                                // 2-8.5 over 40 updates at 60 beams: the fits' noise). Scales with laser_max_beams.
  double separation_xy = 1.0;   // place_separation_xy [m]: poses closer than this in position ...
  double separation_yaw = 0.5;  // place_separation_yaw [rad]: ... and heading are one place
  int max_places = 16;          // place_max: places tracked at most (the best by evidence)
  int candidates = 16;          // place_candidates: new modes of the particle set fitted per update (8x as
                                // many at the first update after a spread, when every place is new)
  int history = 25;             // place_history: a place found later is judged on the scans of this many
                                // updates before (along the best place's fitted path), level with the best before
};

// The live hand-off to the graph localizer (see handoff_monitor.h for the protocol).
struct HandoffConfig {
  bool enabled = true;            // handoff: hand the converged pose to the graph localizer and go dormant
  double cov_threshold = 0.05;    // handoff_cov_threshold [m², m², rad²]: cov[0], cov[7], cov[35] all below it
  int min_updates = 5;            // handoff_min_updates: filter updates since the (re)initialization first
  double min_match_score = 0.3;   // handoff_min_match_score: share of beams the map must explain at the pose
                                  // (a look-alike room converges too, but explains fewer beams). Furniture a
                                  // BIM does not have hides walls: at the true pose in a furnished room only
                                  // 0.2-0.6 of the beams reach a mapped wall; the graph localizer confirms.
  double timeout = 5.0;           // handoff_timeout [s]: wait this long for graph_localizer TRACKING
  double retry_interval = 5.0;    // handoff_retry_interval [s]: after a timeout or rejection, wait before resending
};

// Everything GmclFilter needs, ROS parameter names in the comments.
struct GmclConfig {
  // --- Particles (MRPT CParticleFilter with KLD-sampling; AMCL names) ---
  int min_particles = 100;        // min_particles: KLD lower bound
  int max_particles = 5000;       // max_particles: KLD upper bound
  int spread_particles = 20000;   // spread_particles: particles of a global spread (SER or free space); the
                                  // next update's KLD-sampling trims them to max_particles. Sparse spreads let
                                  // the true pose go unsampled in a building with look-alike rooms.
  double kld_err = 0.01;          // kld_err: KLD bound on the error between true and estimated posterior
  double kld_z = 0.99;            // kld_z: upper standard-normal quantile of (1 - p), p = error probability
  double kld_bin_xy = 0.5;        // kld_bin_xy [m]: KLD histogram cell in x and y (AMCL's fixed 0.5; 0.25 kept
                                  // 1.6x the particles in tracking for the same error)
  double kld_bin_yaw = 10.0 * M_PI / 180.0;  // kld_bin_yaw [rad]: KLD histogram cell in yaw (AMCL: 10 deg)

  // --- Laser (MRPT likelihood field, lmLikelihoodField_Thrun, or the ray-cast beam model) ---
  LaserModel laser_model_type = LaserModel::kBeam;  // laser_model_type: "beam" or "likelihood_field"
  int laser_max_beams = 60;       // laser_max_beams: evenly spaced beams used per scan in the likelihood (AMCL's
                                  // default is 30: on the bench's cluttered S3-1 that handed off a wrong pose in
                                  // 8-10 of 10 global localizations against 2 of 10 with 60, and tracked S1 at
                                  // 0.47 deg against 0.30; the cost of an update is proportional to it)
  double laser_min_range = -1.0;  // laser_min_range [m]: <= 0 uses the scan's range_min
  double laser_max_range = -1.0;  // laser_max_range [m]: <= 0 uses the scan's range_max (also the energy's r_max)
  double laser_z_hit = 0.95;      // laser_z_hit: weight of the hit (Gaussian) part
  double laser_z_rand = 0.05;     // laser_z_rand: weight of the uniform random part
  double laser_z_short = 0.5;     // laser_z_short: beam model: weight of the short-reading part (unmapped
                                  // obstacles in front of the expected wall; high for a BIM-only map)
  double laser_lambda_short = 0.5;  // laser_lambda_short [1/m]: beam model: decay of the short-reading part
  double laser_sigma_hit = 0.2;   // laser_sigma_hit [m]: std. dev. of the hit part
  double laser_likelihood_max_dist = 0.5;  // laser_likelihood_max_dist [m]: distance searched for the nearest wall
  double laser_likelihood_power = 0.2;     // laser_likelihood_power: scan log-likelihood multiplied by this
                                           // (MRPT's powFactor role; < 1 tempers the product over beams)

  // --- Odometry (MRPT CActionRobotMovement2D) ---
  OdomModel odom_model_type = OdomModel::kDiff;  // odom_model_type: "diff" or "omni"
  // Noise growth as standard deviations (MRPT), not AMCL's variances: AMCL's alpha ~ ours squared.
  double odom_alpha1 = 0.2;       // odom_alpha1 [rad/rad]: rotation noise from rotation
  double odom_alpha2 = 0.2;       // odom_alpha2 [rad/m]: rotation noise from translation
  double odom_alpha3 = 0.2;       // odom_alpha3 [m/m]: translation noise from translation
  double odom_alpha4 = 0.2;       // odom_alpha4 [m/rad]: translation noise from rotation
  double odom_alpha5 = 0.2;       // odom_alpha5 [m/m]: strafe noise (omni: x and y share max(alpha3, alpha5))
  double update_min_d = 0.2;      // update_min_d [m]: translation that triggers a filter update
  double update_min_a = M_PI / 6.0;  // update_min_a [rad]: rotation that triggers a filter update

  // --- Recovery (AMCL's w_slow / w_fast; 0 and 0 disable it) ---
  double recovery_alpha_slow = 0.001;  // recovery_alpha_slow: decay of the long-term likelihood average
  double recovery_alpha_fast = 0.1;    // recovery_alpha_fast: decay of the short-term likelihood average

  // --- Start (AMCL names) ---
  bool global_localization_at_start = false;  // global_localization_at_start (launch: global:=true)
  double initial_pose_x = 0.0;    // initial_pose_x [m]
  double initial_pose_y = 0.0;    // initial_pose_y [m]
  double initial_pose_a = 0.0;    // initial_pose_a [rad]
  double initial_cov_xx = 0.25;   // initial_cov_xx [m²]
  double initial_cov_yy = 0.25;   // initial_cov_yy [m²]
  double initial_cov_aa = (M_PI / 12.0) * (M_PI / 12.0);  // initial_cov_aa [rad²]

  // --- GMCL's additions over AMCL (all three off = the AMCL-like baseline) ---
  bool use_ser = true;            // use_ser: global spread and recovery draw from the SER, not all free space
  double ser_energy_threshold = 0.05;  // ser_energy_threshold: |E_scan - E_map| below this is "similar" (GMCL)
  double ser_clutter_margin = 0.05;    // ser_clutter_margin: also similar if E_map is up to this much further
                                       // below E_scan (unmapped furniture and people only raise E_scan)
  EnergyMapConfig energy;         // energy_* (see EnergyMapConfig)
  bool use_optimal = true;        // use_optimal: the optimal filter
  int optimal_samples = 10;       // optimal_samples: GMCL's N_aux motion samples per particle
  bool use_intelligent = true;    // use_intelligent: the intelligent filter
  double intelligent_fraction = 1.0 / 3.0;  // intelligent_fraction: share of the low-weight particles moved
  double crossover_alpha = 0.5;   // crossover_alpha: alpha of crossover and mutation
  double mutation_probability = 0.1;  // mutation_probability: a moved particle mutates instead of crossing over

  // --- Relocalization after the graph localizer lost track ---
  double wake_local_fraction = 0.25;  // wake_local_fraction: particles around the last good pose, added to a
                                      // full global spread, as a share of spread_particles
  double wake_local_std_xy = 0.5;     // wake_local_std_xy [m]
  double wake_local_std_yaw = 0.3;    // wake_local_std_yaw [rad]

  PlaceConfig places;             // place_* (see PlaceConfig)
  HandoffConfig handoff;          // handoff_* (see HandoffConfig)

  uint32_t seed = 0;              // seed: random seed of MRPT's and our generators; 0 = from the clock
};

}  // namespace gmcl_handoff
