// AMCL's recovery from a lost track (Augmented MCL, Probabilistic Robotics 8.3.5): short- and long-term
// averages of the observation likelihood decide the share of particles replaced by fresh global guesses.
#pragma once

namespace gmcl_handoff {

// Works on log-likelihoods throughout: a scan's likelihood is a product over beams, far below what a
// double holds in linear form. Both averages start at 0 after a reset, as AMCL's do, but are read
// bias-corrected (divided by 1 - (1 - alpha)^n): AMCL's raw w_slow lags so far behind for the first
// ~1 / alpha_slow updates that a kidnapping soon after a global localization goes unnoticed for seconds.
// Tracks w_slow / w_fast and says what share of the particles to replace.
class RandomInjection {
 public:
  RandomInjection(double alpha_slow, double alpha_fast) : alpha_slow_(alpha_slow), alpha_fast_(alpha_fast) {}

  bool enabled() const { return alpha_slow_ > 0.0 && alpha_fast_ > 0.0; }
  // Forgets both averages (after a global localization or a new initial pose), as AMCL does.
  void reset();
  // The log of the weighted mean observation likelihood of the last update.
  void update(double log_mean_likelihood);
  // max(0, 1 - w_fast / w_slow); 0 while disabled.
  double injectionProbability() const;


 private:
  double alpha_slow_, alpha_fast_;
  double log_slow_ = -1e300, log_fast_ = -1e300;  // log w_slow, log w_fast (-1e300: w = 0)
  long updates_ = 0;                                // since the reset
};

}  // namespace gmcl_handoff
