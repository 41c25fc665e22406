#include "gmcl_handoff/random_injection.h"

#include <algorithm>
#include <cmath>

namespace gmcl_handoff {

namespace {

// log((1 - alpha) * exp(log_w) + alpha * exp(log_x)) without leaving log space.
double blend(double log_w, double log_x, double alpha) {
  const double a = std::log1p(-alpha) + log_w, b = std::log(alpha) + log_x;
  const double m = std::max(a, b);
  return m + std::log(std::exp(a - m) + std::exp(b - m));
}

// log of the bias-corrected average: an average started at 0 holds only 1 - (1 - alpha)^n of the mean.
double corrected(double log_w, double alpha, long n) {
  return log_w - std::log(-std::expm1(static_cast<double>(n) * std::log1p(-alpha)));
}

}  // namespace

void RandomInjection::reset() {
  log_slow_ = log_fast_ = -1e300;
  updates_ = 0;
}

void RandomInjection::update(double log_mean_likelihood) {
  if (!enabled() || !std::isfinite(log_mean_likelihood)) return;
  log_slow_ = blend(log_slow_, log_mean_likelihood, alpha_slow_);
  log_fast_ = blend(log_fast_, log_mean_likelihood, alpha_fast_);
  ++updates_;
}

double RandomInjection::injectionProbability() const {
  if (!enabled() || updates_ == 0) return 0.0;
  const double ratio = corrected(log_fast_, alpha_fast_, updates_) - corrected(log_slow_, alpha_slow_, updates_);
  return std::max(0.0, 1.0 - std::exp(ratio));
}

}  // namespace gmcl_handoff
