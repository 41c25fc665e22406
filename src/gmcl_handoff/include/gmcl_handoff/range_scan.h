// A planar laser scan as the core sees it (sensor_msgs/LaserScan's fields without ROS, plus the laser's
// mounting), the REP 117 reading of its ranges, GMCL's scan energy and the MRPT observation.
#pragma once

#include <mrpt/math/TPose2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <string>
#include <vector>

namespace gmcl_handoff {

// One scan in sensor_msgs/LaserScan conventions, with the laser's pose on the robot.
struct RangeScan {
  double stamp = 0.0;            // s
  double angle_min = 0.0;        // rad, first beam in the laser frame (counter-clockwise positive)
  double angle_increment = 0.0;  // rad between beams (negative for a clockwise scanner)
  double range_min = 0.0;        // m
  double range_max = 0.0;        // m
  std::vector<float> ranges;     // m
  mrpt::math::TPose2D laser_pose;  // laser in base_link [m, m, rad]

  double angle(size_t i) const { return angle_min + static_cast<double>(i) * angle_increment; }
};

// How a single range reads (REP 117).
enum class Beam : uint8_t {
  kHit,       // a return within [range_min, range_max)
  kNoReturn,  // +Inf or >= range_max: nothing within range (the energy counts it 0, the likelihood skips it)
  kInvalid,   // NaN, -Inf (too close), negative or below range_min: an error, skipped
};

Beam classifyBeam(float range, double range_min, double range_max);

// The range limits in force: the scan's own, or the configured ones where those are > 0 (AMCL's rule).
struct RangeLimits {
  double min = 0.0, max = 0.0;
};
RangeLimits effectiveLimits(const RangeScan& scan, double laser_min_range, double laser_max_range);

// Empty when the scan can be used; otherwise why not, for the log (no beams, non-finite or zero angles,
// range_max not positive, range_min above range_max).
std::string validateScan(const RangeScan& scan, const RangeLimits& limits);

// Number of hits (for "no usable beam" checks and the match score).
size_t countHits(const RangeScan& scan, const RangeLimits& limits);

// GMCL's scan energy: the mean over beams taken every `step` rad across the field of view of
// (1 - r / r_max), where no-return and invalid beams count 0. `step` <= the beam spacing uses every beam.
double scanEnergy(const RangeScan& scan, const RangeLimits& limits, double step);

// Field of view of the scan relative to the laser's x axis: [lo, hi] with lo <= hi.
void fieldOfView(const RangeScan& scan, double* lo, double* hi);

// The scan as an MRPT observation for the likelihood field: every k-th beam so that at most `max_beams`
// remain (evenly spaced, as MRPT's beam layout requires), hits valid, everything else marked invalid.
// The sensor pose folds in an asymmetric field of view and clockwise scanners. Null below two beams.
mrpt::obs::CObservation2DRangeScan::Ptr toObservation(const RangeScan& scan, const RangeLimits& limits,
                                                      int max_beams);

}  // namespace gmcl_handoff
