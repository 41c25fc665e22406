// Summary statistics the benchmark and replay tools print (gmcl_benchmark, gmcl_replay, graph_localizer_replay).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace ogm2pgbm {

// The q-quantile (0..1) with linear interpolation between order statistics; NaN for no values.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  return i + 1 < v.size() ? v[i] + (pos - i) * (v[i + 1] - v[i]) : v[i];
}

// Root mean square of v[from..]; NaN for no values.
inline double rms(const std::vector<double>& v, size_t from = 0) {
  double s = 0.0;
  size_t n = 0;
  for (size_t i = from; i < v.size(); ++i) s += v[i] * v[i], ++n;
  return n ? std::sqrt(s / n) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace ogm2pgbm
