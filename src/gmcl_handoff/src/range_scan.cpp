#include "gmcl_handoff/range_scan.h"

#include <algorithm>
#include <cmath>

#include "ogm2pgbm/ray_caster.h"

namespace gmcl_handoff {

Beam classifyBeam(float range, double range_min, double range_max) {
  if (std::isnan(range) || range < 0.0f) return Beam::kInvalid;  // NaN, -Inf, negative
  if (std::isinf(range) || range >= range_max) return Beam::kNoReturn;
  if (range < range_min) return Beam::kInvalid;
  return Beam::kHit;
}

RangeLimits effectiveLimits(const RangeScan& scan, double laser_min_range, double laser_max_range) {
  RangeLimits l;
  l.min = laser_min_range > 0.0 ? laser_min_range : scan.range_min;
  l.max = laser_max_range > 0.0 ? laser_max_range : scan.range_max;
  if (!std::isfinite(l.min) || l.min < 0.0) l.min = 0.0;
  return l;
}

std::string validateScan(const RangeScan& scan, const RangeLimits& limits) {
  if (scan.ranges.empty()) return "the scan has no beams";
  const std::string layout = ogm2pgbm::beamLayoutProblem(scan.angle_min, scan.angle_increment, scan.ranges.size());
  if (!layout.empty()) return layout;
  if (!std::isfinite(limits.max) || limits.max <= 0.0) return "the scan's range_max is not a positive number";
  if (limits.min >= limits.max) return "the scan's range_min is not below its range_max";
  return "";
}

size_t countHits(const RangeScan& scan, const RangeLimits& limits) {
  size_t n = 0;
  for (float r : scan.ranges) n += classifyBeam(r, limits.min, limits.max) == Beam::kHit;
  return n;
}

double scanEnergy(const RangeScan& scan, const RangeLimits& limits, double step) {
  const size_t n = scan.ranges.size();
  if (n == 0 || limits.max <= 0.0) return 0.0;
  const double inc = std::abs(scan.angle_increment);
  const size_t stride = inc > 0.0 ? std::max<size_t>(1, static_cast<size_t>(std::lround(step / inc))) : 1;
  double sum = 0.0;
  size_t used = 0;
  for (size_t i = 0; i < n; i += stride, ++used) {
    const float r = scan.ranges[i];
    if (classifyBeam(r, limits.min, limits.max) == Beam::kHit) sum += 1.0 - r / limits.max;
  }
  return used ? sum / static_cast<double>(used) : 0.0;
}

void fieldOfView(const RangeScan& scan, double* lo, double* hi) {
  const double a0 = scan.angle_min;
  const double a1 = scan.angle(scan.ranges.empty() ? 0 : scan.ranges.size() - 1);
  *lo = std::min(a0, a1);
  *hi = std::max(a0, a1);
}

mrpt::obs::CObservation2DRangeScan::Ptr toObservation(const RangeScan& scan, const RangeLimits& limits,
                                                      int max_beams) {
  const size_t n = scan.ranges.size();
  if (n < 2) return nullptr;  // MRPT's beam layout needs two beams to define the spacing
  const size_t stride =
      max_beams > 1 && n > static_cast<size_t>(max_beams) ? (n - 1 + max_beams - 2) / (max_beams - 1) : 1;
  const size_t m = (n - 1) / stride + 1;
  auto obs = mrpt::obs::CObservation2DRangeScan::Create();
  obs->resizeScan(m);
  // MRPT spreads m beams evenly over `aperture`, centred on the sensor's x axis, counter-clockwise.
  const double step = scan.angle_increment * static_cast<double>(stride);
  const double first = scan.angle_min, last = scan.angle_min + step * static_cast<double>(m - 1);
  obs->aperture = static_cast<float>(std::abs(last - first));
  obs->rightToLeft = scan.angle_increment >= 0.0;
  obs->maxRange = static_cast<float>(limits.max);
  obs->sensorPose = mrpt::poses::CPose3D(scan.laser_pose.x, scan.laser_pose.y, 0.0,
                                         scan.laser_pose.phi + 0.5 * (first + last), 0.0, 0.0);
  for (size_t k = 0; k < m; ++k) {
    const float r = scan.ranges[k * stride];
    const bool hit = classifyBeam(r, limits.min, limits.max) == Beam::kHit;
    obs->setScanRange(k, hit ? r : static_cast<float>(limits.max));
    obs->setScanRangeValidity(k, hit);
  }
  obs->timestamp = mrpt::Clock::fromDouble(scan.stamp);
  return obs;
}

}  // namespace gmcl_handoff
