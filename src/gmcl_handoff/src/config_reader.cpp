#include "gmcl_handoff/config_reader.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <sstream>

namespace gmcl_handoff {

namespace {

void get(const ParameterSource& s, const std::string& name, bool* v) { s.get(name, v); }
void get(const ParameterSource& s, const std::string& name, int* v) { s.get(name, v); }
void get(const ParameterSource& s, const std::string& name, double* v) { s.get(name, v); }
void get(const ParameterSource& s, const std::string& name, std::string* v) { s.get(name, v); }
void get(const ParameterSource& s, const std::string& name, uint32_t* value) {
  int v = static_cast<int>(*value);
  s.get(name, &v);
  *value = static_cast<uint32_t>(std::max(0, v));
}

// A value outside [lo, hi] is reported and replaced by the default.
template <class T>
void checkRange(const std::function<void(const std::string&)>& error, const std::string& name, T* value, T fallback,
                T lo, T hi) {
  if (!(*value >= lo && *value <= hi)) {
    std::ostringstream m;
    m << "parameter " << name << " = " << *value << " is outside [" << lo << ", " << hi << "]; using " << fallback;
    error(m.str());
    *value = fallback;
  }
}

}  // namespace

bool readGmclConfig(const ParameterSource& s, GmclConfig* c, const std::function<void(const std::string&)>& error) {
  const GmclConfig d;
  get(s, "min_particles", &c->min_particles);
  get(s, "max_particles", &c->max_particles);
  checkRange(error, "min_particles", &c->min_particles, d.min_particles, 1, 1000000);
  checkRange(error, "max_particles", &c->max_particles, std::max(d.max_particles, c->min_particles), c->min_particles, 1000000);
  get(s, "spread_particles", &c->spread_particles);
  checkRange(error, "spread_particles", &c->spread_particles, d.spread_particles, 1, 10000000);
  get(s, "kld_err", &c->kld_err);
  get(s, "kld_z", &c->kld_z);
  get(s, "kld_bin_xy", &c->kld_bin_xy);
  get(s, "kld_bin_yaw", &c->kld_bin_yaw);
  checkRange(error, "kld_err", &c->kld_err, d.kld_err, 1e-6, 1.0);
  checkRange(error, "kld_bin_xy", &c->kld_bin_xy, d.kld_bin_xy, 1e-3, 100.0);
  checkRange(error, "kld_bin_yaw", &c->kld_bin_yaw, d.kld_bin_yaw, 1e-3, 7.0);

  std::string laser_model = c->laser_model_type == LaserModel::kBeam ? "beam" : "likelihood_field";
  get(s, "laser_model_type", &laser_model);
  if (laser_model == "beam") c->laser_model_type = LaserModel::kBeam;
  else if (laser_model == "likelihood_field") c->laser_model_type = LaserModel::kLikelihoodField;
  else error("laser_model_type '" + laser_model + "' is neither 'beam' nor 'likelihood_field'; using '" +
             (c->laser_model_type == LaserModel::kBeam ? "beam" : "likelihood_field") + "'");
  get(s, "laser_max_beams", &c->laser_max_beams);
  checkRange(error, "laser_max_beams", &c->laser_max_beams, d.laser_max_beams, 2, 100000);
  get(s, "laser_min_range", &c->laser_min_range);
  get(s, "laser_max_range", &c->laser_max_range);
  get(s, "laser_z_hit", &c->laser_z_hit);
  get(s, "laser_z_rand", &c->laser_z_rand);
  get(s, "laser_z_short", &c->laser_z_short);
  get(s, "laser_lambda_short", &c->laser_lambda_short);
  checkRange(error, "laser_lambda_short", &c->laser_lambda_short, d.laser_lambda_short, 1e-3, 100.0);
  get(s, "laser_sigma_hit", &c->laser_sigma_hit);
  checkRange(error, "laser_sigma_hit", &c->laser_sigma_hit, d.laser_sigma_hit, 1e-3, 10.0);
  get(s, "laser_likelihood_max_dist", &c->laser_likelihood_max_dist);
  checkRange(error, "laser_likelihood_max_dist", &c->laser_likelihood_max_dist, d.laser_likelihood_max_dist, 0.01, 10.0);
  get(s, "laser_likelihood_power", &c->laser_likelihood_power);
  checkRange(error, "laser_likelihood_power", &c->laser_likelihood_power, d.laser_likelihood_power, 1e-3, 10.0);

  std::string model = c->odom_model_type == OdomModel::kOmni ? "omni" : "diff";
  get(s, "odom_model_type", &model);
  if (model == "diff" || model == "diff-corrected") c->odom_model_type = OdomModel::kDiff;
  else if (model == "omni" || model == "omni-corrected") c->odom_model_type = OdomModel::kOmni;
  else error("odom_model_type '" + model + "' is neither 'diff' nor 'omni'; using 'diff'");
  get(s, "odom_alpha1", &c->odom_alpha1);
  get(s, "odom_alpha2", &c->odom_alpha2);
  get(s, "odom_alpha3", &c->odom_alpha3);
  get(s, "odom_alpha4", &c->odom_alpha4);
  get(s, "odom_alpha5", &c->odom_alpha5);
  get(s, "update_min_d", &c->update_min_d);
  get(s, "update_min_a", &c->update_min_a);
  get(s, "recovery_alpha_slow", &c->recovery_alpha_slow);
  get(s, "recovery_alpha_fast", &c->recovery_alpha_fast);
  checkRange(error, "recovery_alpha_slow", &c->recovery_alpha_slow, d.recovery_alpha_slow, 0.0, 1.0);
  checkRange(error, "recovery_alpha_fast", &c->recovery_alpha_fast, d.recovery_alpha_fast, 0.0, 1.0);

  get(s, "global_localization_at_start", &c->global_localization_at_start);
  const bool has_initial_pose =
      s.has("initial_pose_x") || s.has("initial_pose_y") || s.has("initial_pose_a");
  get(s, "initial_pose_x", &c->initial_pose_x);
  get(s, "initial_pose_y", &c->initial_pose_y);
  get(s, "initial_pose_a", &c->initial_pose_a);
  get(s, "initial_cov_xx", &c->initial_cov_xx);
  get(s, "initial_cov_yy", &c->initial_cov_yy);
  get(s, "initial_cov_aa", &c->initial_cov_aa);

  get(s, "use_ser", &c->use_ser);
  get(s, "ser_energy_threshold", &c->ser_energy_threshold);
  get(s, "ser_clutter_margin", &c->ser_clutter_margin);
  get(s, "energy_cell_spacing", &c->energy.cell_spacing);
  get(s, "energy_directions", &c->energy.directions);
  get(s, "energy_min_clearance", &c->energy.min_clearance);
  get(s, "energy_threads", &c->energy.threads);
  checkRange(error, "energy_cell_spacing", &c->energy.cell_spacing, d.energy.cell_spacing, 0.01, 10.0);
  checkRange(error, "energy_directions", &c->energy.directions, d.energy.directions, 4, 3600);
  get(s, "use_optimal", &c->use_optimal);
  get(s, "optimal_samples", &c->optimal_samples);
  checkRange(error, "optimal_samples", &c->optimal_samples, d.optimal_samples, 1, 1000);
  get(s, "use_intelligent", &c->use_intelligent);
  get(s, "intelligent_fraction", &c->intelligent_fraction);
  get(s, "crossover_alpha", &c->crossover_alpha);
  get(s, "mutation_probability", &c->mutation_probability);
  checkRange(error, "intelligent_fraction", &c->intelligent_fraction, d.intelligent_fraction, 0.0, 1.0);
  checkRange(error, "crossover_alpha", &c->crossover_alpha, d.crossover_alpha, 0.0, 1.0);
  checkRange(error, "mutation_probability", &c->mutation_probability, d.mutation_probability, 0.0, 1.0);
  get(s, "wake_local_fraction", &c->wake_local_fraction);
  get(s, "wake_local_std_xy", &c->wake_local_std_xy);
  get(s, "wake_local_std_yaw", &c->wake_local_std_yaw);
  checkRange(error, "wake_local_fraction", &c->wake_local_fraction, d.wake_local_fraction, 0.0, 10.0);

  get(s, "place_tracking", &c->places.enabled);
  get(s, "place_log_ratio", &c->places.log_ratio);
  get(s, "place_separation_xy", &c->places.separation_xy);
  get(s, "place_separation_yaw", &c->places.separation_yaw);
  get(s, "place_max", &c->places.max_places);
  get(s, "place_candidates", &c->places.candidates);
  get(s, "place_history", &c->places.history);
  checkRange(error, "place_log_ratio", &c->places.log_ratio, d.places.log_ratio, 0.0, 1e6);
  checkRange(error, "place_separation_xy", &c->places.separation_xy, d.places.separation_xy, 1e-3, 100.0);
  checkRange(error, "place_separation_yaw", &c->places.separation_yaw, d.places.separation_yaw, 1e-3, 7.0);
  checkRange(error, "place_max", &c->places.max_places, d.places.max_places, 1, 10000);
  checkRange(error, "place_candidates", &c->places.candidates, d.places.candidates, 0, 10000);
  checkRange(error, "place_history", &c->places.history, d.places.history, 0, 10000);

  get(s, "handoff", &c->handoff.enabled);
  get(s, "handoff_cov_threshold", &c->handoff.cov_threshold);
  get(s, "handoff_min_updates", &c->handoff.min_updates);
  get(s, "handoff_min_match_score", &c->handoff.min_match_score);
  get(s, "handoff_timeout", &c->handoff.timeout);
  get(s, "handoff_retry_interval", &c->handoff.retry_interval);
  get(s, "seed", &c->seed);
  return c->global_localization_at_start || !has_initial_pose;
}

}  // namespace gmcl_handoff
