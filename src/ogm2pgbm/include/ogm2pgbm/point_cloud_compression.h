// Cartographer's CompressedPointCloud encoding: 1 mm integer coordinates, 10 bits per coordinate,
// grouped in cubic blocks of 1.024 m.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace ogm2pgbm {

// Encoding constants (FORMATS.md): coordinates are rounded to kPointCloudPrecision and split into a
// block index (the high bits) and a 10-bit offset inside the block.
constexpr double kPointCloudPrecision = 0.001;  // m per unit
constexpr int kPointCloudBitsPerCoordinate = 10;
constexpr int kPointCloudCellsPerBlock = 1 << kPointCloudBitsPerCoordinate;  // 1024 -> 1.024 m blocks
// The largest |coordinate| we encode: block indices must fit int32 comfortably (and no scan is 1000 km).
constexpr double kPointCloudMaxAbsCoordinate = 1.0e6;  // m

// The fields of the CompressedPointCloud message.
struct CompressedPointCloud {
  int num_points = 0;
  // Per block: [count, block_x, block_y, block_z], then `count` words ((z << 10 | y) << 10) | x.
  std::vector<int32_t> point_data;
};

// Encodes points to 1 mm. Consecutive points in the same block share one block header, so the point
// order survives the round trip (Cartographer's own encoder groups by block and reorders; both decode
// the same way). Throws std::invalid_argument for non-finite points or |c| > kPointCloudMaxAbsCoordinate.
CompressedPointCloud compressPointCloud(const std::vector<Eigen::Vector3f>& points);

// Decodes any well-formed encoding (ours or Cartographer's). Throws std::invalid_argument when the
// data is malformed: a block header cut short, a count running past the data, a point word with bits
// above 30 set, or a total different from num_points. Never allocates more than point_data's size.
std::vector<Eigen::Vector3f> decompressPointCloud(const CompressedPointCloud& cloud);

}  // namespace ogm2pgbm
