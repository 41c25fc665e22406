// REP 117 beam classes, GMCL's scan energy and the MRPT observation built from a scan.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "gmcl_handoff/range_scan.h"

namespace gmcl_handoff {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

RangeScan scanOf(std::vector<float> ranges, double angle_min = -M_PI / 2, double inc = M_PI / 180) {
  RangeScan s;
  s.angle_min = angle_min;
  s.angle_increment = inc;
  s.range_min = 0.1;
  s.range_max = 10.0;
  s.ranges = std::move(ranges);
  return s;
}

TEST(RangeScan, ClassifiesBeamsAsRep117) {
  EXPECT_EQ(classifyBeam(2.0f, 0.1, 10.0), Beam::kHit);
  EXPECT_EQ(classifyBeam(kInf, 0.1, 10.0), Beam::kNoReturn);
  EXPECT_EQ(classifyBeam(10.0f, 0.1, 10.0), Beam::kNoReturn);
  EXPECT_EQ(classifyBeam(12.0f, 0.1, 10.0), Beam::kNoReturn);
  EXPECT_EQ(classifyBeam(-kInf, 0.1, 10.0), Beam::kInvalid);
  EXPECT_EQ(classifyBeam(kNaN, 0.1, 10.0), Beam::kInvalid);
  EXPECT_EQ(classifyBeam(-1.0f, 0.1, 10.0), Beam::kInvalid);
  EXPECT_EQ(classifyBeam(0.05f, 0.1, 10.0), Beam::kInvalid);
}

TEST(RangeScan, EnergyCountsNoReturnAndInvalidBeamsAsZero) {
  const RangeScan s = scanOf({5.0f, kInf, kNaN, 2.5f});
  const RangeLimits l = effectiveLimits(s, -1, -1);
  // (1 - 0.5) + 0 + 0 + (1 - 0.25) over 4 beams.
  EXPECT_NEAR(scanEnergy(s, l, 0.0), (0.5 + 0.75) / 4.0, 1e-9);
  // Every second beam: 5.0 and NaN.
  EXPECT_NEAR(scanEnergy(s, l, 2 * M_PI / 180), 0.5 / 2.0, 1e-9);
}

TEST(RangeScan, ConfiguredLimitsOverrideTheScans) {
  const RangeScan s = scanOf({5.0f});
  const RangeLimits l = effectiveLimits(s, 0.5, 4.0);
  EXPECT_DOUBLE_EQ(l.min, 0.5);
  EXPECT_DOUBLE_EQ(l.max, 4.0);
  EXPECT_EQ(countHits(s, l), 0u);  // 5 m is beyond the configured 4 m
}

TEST(RangeScan, RejectsUnusableScansWithAReason) {
  EXPECT_FALSE(validateScan(scanOf({}), {0.1, 10}).empty());
  RangeScan s = scanOf({1.0f, 2.0f});
  s.angle_increment = 0.0;
  EXPECT_FALSE(validateScan(s, {0.1, 10}).empty());
  s = scanOf({1.0f, 2.0f});
  s.angle_min = std::nan("");
  EXPECT_FALSE(validateScan(s, {0.1, 10}).empty());
  EXPECT_FALSE(validateScan(scanOf({1.0f}), {0.1, -1}).empty());
  EXPECT_FALSE(validateScan(scanOf({1.0f}), {11, 10}).empty());
  EXPECT_TRUE(validateScan(scanOf({1.0f, 2.0f}), {0.1, 10}).empty());
}

TEST(RangeScan, ObservationKeepsAtMostMaxBeamsWithTheirAngles) {
  std::vector<float> r(1081);
  for (size_t i = 0; i < r.size(); ++i) r[i] = 1.0f + 0.001f * i;
  r[19] = kNaN;
  RangeScan s = scanOf(r, -0.75 * M_PI, 1.5 * M_PI / 1080);
  s.laser_pose = {0.2, 0.0, 0.1};
  const auto obs = toObservation(s, effectiveLimits(s, -1, -1), 60);
  ASSERT_TRUE(obs);
  ASSERT_LE(obs->getScanSize(), 60u);
  const size_t stride = 19;  // ceil(1080 / 59)
  ASSERT_EQ(obs->getScanSize(), 1080 / stride + 1);
  for (size_t k = 0; k < obs->getScanSize(); ++k) {
    const double expected = s.angle(k * stride) + 0.1;  // in the base frame
    EXPECT_NEAR(obs->getScanAngle(k) + obs->sensorPose.yaw(), expected, 1e-5) << k;
    EXPECT_EQ(obs->getScanRangeValidity(k), k != 1);  // beam 19 was NaN
  }
  EXPECT_NEAR(obs->sensorPose.x(), 0.2, 1e-9);
}

TEST(RangeScan, ObservationOfAClockwiseScanner) {
  RangeScan s = scanOf({1, 2, 3, 4, 5}, M_PI / 4, -M_PI / 8);
  const auto obs = toObservation(s, effectiveLimits(s, -1, -1), 60);
  ASSERT_TRUE(obs);
  for (size_t k = 0; k < 5; ++k) EXPECT_NEAR(obs->getScanAngle(k) + obs->sensorPose.yaw(), s.angle(k), 1e-6);
}

}  // namespace
}  // namespace gmcl_handoff
