#include "ogm2pgbm/point_cloud_compression.h"

#include <cmath>
#include <string>

namespace ogm2pgbm {
namespace {

constexpr int32_t kCellMask = kPointCloudCellsPerBlock - 1;

// Floor division by 1024 for negative numbers too (a right shift of a negative int is
// implementation-defined before C++20; this is exact and portable).
int32_t blockOf(int64_t units) {
  return static_cast<int32_t>(units >= 0 ? units / kPointCloudCellsPerBlock
                                         : -((-units + kPointCloudCellsPerBlock - 1) / kPointCloudCellsPerBlock));
}

}  // namespace

CompressedPointCloud compressPointCloud(const std::vector<Eigen::Vector3f>& points) {
  CompressedPointCloud out;
  out.num_points = static_cast<int>(points.size());
  out.point_data.reserve(points.size() + 4);
  size_t count_slot = 0;
  int32_t current_block[3] = {0, 0, 0};
  bool have_block = false;
  for (size_t i = 0; i < points.size(); ++i) {
    int64_t units[3];
    int32_t block[3];
    int32_t cell[3];
    for (int k = 0; k < 3; ++k) {
      const double c = points[i][k];
      if (!std::isfinite(c) || std::abs(c) > kPointCloudMaxAbsCoordinate)
        throw std::invalid_argument("point " + std::to_string(i) + " has a non-finite or out-of-range coordinate (" +
                                    std::to_string(c) + " m)");
      units[k] = std::llround(c / kPointCloudPrecision);
      block[k] = blockOf(units[k]);
      cell[k] = static_cast<int32_t>(units[k] - static_cast<int64_t>(block[k]) * kPointCloudCellsPerBlock);
    }
    if (!have_block || block[0] != current_block[0] || block[1] != current_block[1] || block[2] != current_block[2]) {
      count_slot = out.point_data.size();
      out.point_data.push_back(0);
      for (int k = 0; k < 3; ++k) {
        out.point_data.push_back(block[k]);
        current_block[k] = block[k];
      }
      have_block = true;
    }
    ++out.point_data[count_slot];
    out.point_data.push_back((((cell[2] << kPointCloudBitsPerCoordinate) | cell[1]) << kPointCloudBitsPerCoordinate) |
                             cell[0]);
  }
  return out;
}

std::vector<Eigen::Vector3f> decompressPointCloud(const CompressedPointCloud& cloud) {
  const std::vector<int32_t>& data = cloud.point_data;
  if (cloud.num_points < 0)
    throw std::invalid_argument("num_points is negative (" + std::to_string(cloud.num_points) + ")");
  std::vector<Eigen::Vector3f> points;
  // num_points comes from the file: trust it for the reservation only as far as the data backs it.
  points.reserve(std::min<size_t>(static_cast<size_t>(cloud.num_points), data.size()));
  size_t i = 0;
  while (i < data.size()) {
    if (data.size() - i < 4)
      throw std::invalid_argument("block header at word " + std::to_string(i) + " is cut short (" +
                                  std::to_string(data.size() - i) + " of 4 words)");
    const int32_t count = data[i];
    if (count < 0 || static_cast<size_t>(count) > data.size() - i - 4)
      throw std::invalid_argument("block at word " + std::to_string(i) + " claims " + std::to_string(count) +
                                  " points but only " + std::to_string(data.size() - i - 4) + " words follow");
    const int64_t block[3] = {data[i + 1], data[i + 2], data[i + 3]};
    i += 4;
    for (int32_t n = 0; n < count; ++n, ++i) {
      const uint32_t word = static_cast<uint32_t>(data[i]);
      if (word >> (3 * kPointCloudBitsPerCoordinate))
        throw std::invalid_argument("point word " + std::to_string(i) + " has bits above bit 29 set");
      Eigen::Vector3f p;
      for (int k = 0; k < 3; ++k) {
        const int64_t cell = (word >> (k * kPointCloudBitsPerCoordinate)) & kCellMask;
        p[k] = static_cast<float>(static_cast<double>(block[k] * kPointCloudCellsPerBlock + cell) * kPointCloudPrecision);
      }
      points.push_back(p);
    }
  }
  if (points.size() != static_cast<size_t>(cloud.num_points))
    throw std::invalid_argument("num_points is " + std::to_string(cloud.num_points) + " but the data holds " +
                                std::to_string(points.size()) + " points");
  return points;
}

}  // namespace ogm2pgbm
