#include "ogm2pgbm/pose_graph_map.h"

#include <algorithm>
#include <cmath>

namespace ogm2pgbm {

Rigid3 Rigid3::from2D(double x, double y, double yaw) {
  Rigid3 t;
  t.translation = Eigen::Vector3d(x, y, 0.0);
  t.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return t;
}

double Rigid3::yaw() const {
  // Heading of the rotated x axis projected on the xy plane: well defined for any rotation that is
  // mostly about z, which is all a 2D map holds.
  const Eigen::Quaterniond& q = rotation;
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

Rigid3 Rigid3::inverse() const {
  Rigid3 t;
  t.rotation = rotation.conjugate();
  t.translation = -(t.rotation * translation);
  return t;
}

Rigid3 Rigid3::operator*(const Rigid3& other) const {
  Rigid3 t;
  t.rotation = rotation * other.rotation;
  t.translation = rotation * other.translation + translation;
  return t;
}

namespace {
// The value range Cartographer maps [kMinCorrespondenceCost, kMaxCorrespondenceCost] onto.
constexpr int kMinValue = 1;
constexpr int kMaxValue = 32767;
constexpr double kValueScale = (kMaxValue - kMinValue) /
                               (static_cast<double>(kMaxCorrespondenceCost) - kMinCorrespondenceCost);
}  // namespace

uint16_t correspondenceCostToValue(float cost) {
  if (std::isnan(cost)) return kUnknownCell;
  // Double arithmetic so 0.9f maps to exactly 32767 (float rounding would give 32766 or 32768).
  const double lo = kMinCorrespondenceCost, hi = kMaxCorrespondenceCost;
  const double c = std::clamp(static_cast<double>(cost), lo, hi);
  return static_cast<uint16_t>(std::lround((c - lo) * kValueScale) + kMinValue);
}

float valueToCorrespondenceCost(uint16_t value) {
  // The update marker is a transient flag of Cartographer's grid updates, not part of the value.
  const int v = value & ~kUpdateMarker;
  if (v == kUnknownCell) return kMaxCorrespondenceCost;
  return static_cast<float>(kMinCorrespondenceCost + (v - kMinValue) / kValueScale);
}

Eigen::Vector2d SubmapGrid::cellCenter(int x_idx, int y_idx) const {
  return Eigen::Vector2d(max_x - (y_idx + 0.5) * resolution, max_y - (x_idx + 0.5) * resolution);
}

bool SubmapGrid::cellIndex(const Eigen::Vector2d& local, int* x_idx, int* y_idx) const {
  const double fx = (max_y - local.y()) / resolution - 0.5;
  const double fy = (max_x - local.x()) / resolution - 0.5;
  // Outside by far (or not finite): reject before converting to int.
  if (!(fx > -1.0 && fy > -1.0 && fx < num_x_cells && fy < num_y_cells)) return false;
  const long xi = std::lround(fx), yi = std::lround(fy);
  if (xi < 0 || yi < 0 || xi >= num_x_cells || yi >= num_y_cells) return false;
  *x_idx = static_cast<int>(xi);
  *y_idx = static_cast<int>(yi);
  return true;
}

double SubmapGrid::probability(int x_idx, int y_idx) const {
  const uint16_t v = value(x_idx, y_idx);
  if ((v & ~kUpdateMarker) == kUnknownCell) return -1.0;
  return 1.0 - valueToCorrespondenceCost(v);
}

int64_t toUniversalTicks(double unix_seconds) {
  // Whole seconds and the fraction apart, so the 1e7 scaling does not lose the sub-microsecond part.
  const double whole = std::floor(unix_seconds);
  const int64_t ticks = static_cast<int64_t>(whole) * 10000000LL +
                        std::llround((unix_seconds - whole) * 1e7);
  return ticks + kUtsEpochOffsetTicks;
}

double fromUniversalTicks(int64_t ticks) {
  const int64_t since_epoch = ticks - kUtsEpochOffsetTicks;
  const int64_t whole = since_epoch / 10000000LL;
  const int64_t rest = since_epoch % 10000000LL;
  return static_cast<double>(whole) + static_cast<double>(rest) * 1e-7;
}

}  // namespace ogm2pgbm
