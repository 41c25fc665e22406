#include "gmcl_handoff/ros_parameters.h"

#include <ros/console.h>

namespace gmcl_handoff {

namespace {

template <class T>
void get(const ros::NodeHandle& pnh, const std::string& name, T* value) {
  pnh.param(name, *value, *value);
}

void get(const ros::NodeHandle& pnh, const std::string& name, uint32_t* value) {
  int v = static_cast<int>(*value);
  pnh.param(name, v, v);
  *value = static_cast<uint32_t>(std::max(0, v));
}

// A value outside [lo, hi] is reported and replaced by the default.
template <class T>
void checkRange(const std::string& name, T* value, T fallback, T lo, T hi) {
  if (!(*value >= lo && *value <= hi)) {
    ROS_ERROR_STREAM("gmcl: parameter " << name << " = " << *value << " is outside [" << lo << ", " << hi
                                        << "]; using " << fallback);
    *value = fallback;
  }
}

}  // namespace

RosParameters readRosParameters(const ros::NodeHandle& pnh, GmclConfig* c) {
  const GmclConfig d;
  RosParameters r;
  get(pnh, "global_frame_id", &r.global_frame_id);
  get(pnh, "odom_frame_id", &r.odom_frame_id);
  get(pnh, "base_frame_id", &r.base_frame_id);
  get(pnh, "transform_tolerance", &r.transform_tolerance);
  get(pnh, "tf_broadcast", &r.tf_broadcast);
  get(pnh, "use_map_topic", &r.use_map_topic);
  get(pnh, "first_map_only", &r.first_map_only);

  get(pnh, "min_particles", &c->min_particles);
  get(pnh, "max_particles", &c->max_particles);
  checkRange("min_particles", &c->min_particles, d.min_particles, 1, 1000000);
  checkRange("max_particles", &c->max_particles, std::max(d.max_particles, c->min_particles), c->min_particles, 1000000);
  get(pnh, "spread_particles", &c->spread_particles);
  checkRange("spread_particles", &c->spread_particles, d.spread_particles, 1, 10000000);
  get(pnh, "kld_err", &c->kld_err);
  get(pnh, "kld_z", &c->kld_z);
  get(pnh, "kld_bin_xy", &c->kld_bin_xy);
  get(pnh, "kld_bin_yaw", &c->kld_bin_yaw);
  checkRange("kld_err", &c->kld_err, d.kld_err, 1e-6, 1.0);
  checkRange("kld_bin_xy", &c->kld_bin_xy, d.kld_bin_xy, 1e-3, 100.0);
  checkRange("kld_bin_yaw", &c->kld_bin_yaw, d.kld_bin_yaw, 1e-3, 7.0);

  get(pnh, "laser_max_beams", &c->laser_max_beams);
  checkRange("laser_max_beams", &c->laser_max_beams, d.laser_max_beams, 2, 100000);
  get(pnh, "laser_min_range", &c->laser_min_range);
  get(pnh, "laser_max_range", &c->laser_max_range);
  get(pnh, "laser_z_hit", &c->laser_z_hit);
  get(pnh, "laser_z_rand", &c->laser_z_rand);
  get(pnh, "laser_sigma_hit", &c->laser_sigma_hit);
  checkRange("laser_sigma_hit", &c->laser_sigma_hit, d.laser_sigma_hit, 1e-3, 10.0);
  get(pnh, "laser_likelihood_max_dist", &c->laser_likelihood_max_dist);
  checkRange("laser_likelihood_max_dist", &c->laser_likelihood_max_dist, d.laser_likelihood_max_dist, 0.01, 10.0);
  get(pnh, "laser_likelihood_power", &c->laser_likelihood_power);
  checkRange("laser_likelihood_power", &c->laser_likelihood_power, d.laser_likelihood_power, 1e-3, 10.0);

  std::string model = c->odom_model_type == OdomModel::kOmni ? "omni" : "diff";
  get(pnh, "odom_model_type", &model);
  if (model == "diff" || model == "diff-corrected") c->odom_model_type = OdomModel::kDiff;
  else if (model == "omni" || model == "omni-corrected") c->odom_model_type = OdomModel::kOmni;
  else ROS_ERROR_STREAM("gmcl: odom_model_type '" << model << "' is neither 'diff' nor 'omni'; using 'diff'");
  get(pnh, "odom_alpha1", &c->odom_alpha1);
  get(pnh, "odom_alpha2", &c->odom_alpha2);
  get(pnh, "odom_alpha3", &c->odom_alpha3);
  get(pnh, "odom_alpha4", &c->odom_alpha4);
  get(pnh, "odom_alpha5", &c->odom_alpha5);
  get(pnh, "update_min_d", &c->update_min_d);
  get(pnh, "update_min_a", &c->update_min_a);
  get(pnh, "recovery_alpha_slow", &c->recovery_alpha_slow);
  get(pnh, "recovery_alpha_fast", &c->recovery_alpha_fast);
  checkRange("recovery_alpha_slow", &c->recovery_alpha_slow, d.recovery_alpha_slow, 0.0, 1.0);
  checkRange("recovery_alpha_fast", &c->recovery_alpha_fast, d.recovery_alpha_fast, 0.0, 1.0);

  get(pnh, "global_localization_at_start", &c->global_localization_at_start);
  const bool has_initial_pose =
      pnh.hasParam("initial_pose_x") || pnh.hasParam("initial_pose_y") || pnh.hasParam("initial_pose_a");
  get(pnh, "initial_pose_x", &c->initial_pose_x);
  get(pnh, "initial_pose_y", &c->initial_pose_y);
  get(pnh, "initial_pose_a", &c->initial_pose_a);
  get(pnh, "initial_cov_xx", &c->initial_cov_xx);
  get(pnh, "initial_cov_yy", &c->initial_cov_yy);
  get(pnh, "initial_cov_aa", &c->initial_cov_aa);
  r.start_global = c->global_localization_at_start || !has_initial_pose;

  get(pnh, "use_ser", &c->use_ser);
  get(pnh, "ser_energy_threshold", &c->ser_energy_threshold);
  get(pnh, "ser_clutter_margin", &c->ser_clutter_margin);
  get(pnh, "energy_cell_spacing", &c->energy.cell_spacing);
  get(pnh, "energy_directions", &c->energy.directions);
  get(pnh, "energy_min_clearance", &c->energy.min_clearance);
  get(pnh, "energy_threads", &c->energy.threads);
  checkRange("energy_cell_spacing", &c->energy.cell_spacing, d.energy.cell_spacing, 0.01, 10.0);
  checkRange("energy_directions", &c->energy.directions, d.energy.directions, 4, 3600);
  get(pnh, "use_optimal", &c->use_optimal);
  get(pnh, "optimal_samples", &c->optimal_samples);
  checkRange("optimal_samples", &c->optimal_samples, d.optimal_samples, 1, 1000);
  get(pnh, "use_intelligent", &c->use_intelligent);
  get(pnh, "intelligent_fraction", &c->intelligent_fraction);
  get(pnh, "crossover_alpha", &c->crossover_alpha);
  get(pnh, "mutation_probability", &c->mutation_probability);
  checkRange("intelligent_fraction", &c->intelligent_fraction, d.intelligent_fraction, 0.0, 1.0);
  checkRange("crossover_alpha", &c->crossover_alpha, d.crossover_alpha, 0.0, 1.0);
  checkRange("mutation_probability", &c->mutation_probability, d.mutation_probability, 0.0, 1.0);
  get(pnh, "wake_local_fraction", &c->wake_local_fraction);
  get(pnh, "wake_local_std_xy", &c->wake_local_std_xy);
  get(pnh, "wake_local_std_yaw", &c->wake_local_std_yaw);
  checkRange("wake_local_fraction", &c->wake_local_fraction, d.wake_local_fraction, 0.0, 10.0);

  get(pnh, "handoff", &c->handoff.enabled);
  get(pnh, "handoff_cov_threshold", &c->handoff.cov_threshold);
  get(pnh, "handoff_min_updates", &c->handoff.min_updates);
  get(pnh, "handoff_min_match_score", &c->handoff.min_match_score);
  get(pnh, "handoff_timeout", &c->handoff.timeout);
  get(pnh, "handoff_retry_interval", &c->handoff.retry_interval);
  get(pnh, "seed", &c->seed);
  return r;
}

}  // namespace gmcl_handoff
