// Pins Cartographer's CompressedPointCloud encoding (FORMATS.md) with hand-computed words.
#include <gtest/gtest.h>

#include <random>

#include "ogm2pgbm/point_cloud_compression.h"

namespace ogm2pgbm {
namespace {

int32_t word(int x, int y, int z) { return (((z << 10) | y) << 10) | x; }

TEST(PointCloudCompression, EncodesPointsInsideTheOriginBlock) {
  // 0.001 m -> unit 1; 0.5 m -> 500; 1.023 m -> 1023 (the last cell of block 0).
  const CompressedPointCloud c = compressPointCloud({{0.001f, 0.5f, 1.023f}, {0.f, 0.f, 0.f}});
  EXPECT_EQ(c.num_points, 2);
  const std::vector<int32_t> expected = {2, 0, 0, 0, word(1, 500, 1023), 0};
  EXPECT_EQ(c.point_data, expected);
  EXPECT_EQ(word(1, 500, 1023), 1073205249);  // ((1023 << 10 | 500) << 10) | 1 = (1047552 + 500) * 1024 + 1
}

TEST(PointCloudCompression, EncodesNegativeCoordinatesWithFloorBlocks) {
  // -0.001 m -> unit -1 -> block -1, cell 1023; -1.024 -> unit -1024 -> block -1, cell 0;
  // -1.025 -> unit -1025 -> block -2, cell 1023.
  const CompressedPointCloud c = compressPointCloud({{-0.001f, -1.024f, 0.f}, {-1.025f, 0.f, 0.f}});
  const std::vector<int32_t> expected = {1, -1, -1, 0, word(1023, 0, 0), 1, -2, 0, 0, word(1023, 0, 0)};
  EXPECT_EQ(c.point_data, expected);
}

TEST(PointCloudCompression, StartsANewBlockAtTheBlockBoundary) {
  // 1.023 m stays in block 0; 1.024 m is cell 0 of block 1; 2.5 m is block 2, cell 452.
  const CompressedPointCloud c = compressPointCloud({{1.023f, 0.f, 0.f}, {1.024f, 0.f, 0.f}, {2.5f, -0.0004f, 0.f}});
  const std::vector<int32_t> expected = {1, 0, 0, 0, word(1023, 0, 0), 1, 1, 0, 0, word(0, 0, 0),
                                         1, 2, 0, 0, word(452, 0, 0)};  // -0.4 mm rounds to 0
  EXPECT_EQ(c.point_data, expected);
}

TEST(PointCloudCompression, DecodesCartographerStyleGroupedBlocks) {
  // Cartographer's encoder groups all points of a block under one header; decode must accept that.
  CompressedPointCloud c;
  c.num_points = 3;
  c.point_data = {2, 1, -1, 0, word(10, 1000, 0), word(0, 0, 0), 1, 0, 0, 0, word(7, 8, 9)};
  const std::vector<Eigen::Vector3f> p = decompressPointCloud(c);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[0].x(), 1.034, 1e-6);
  EXPECT_NEAR(p[0].y(), -0.024, 1e-6);
  EXPECT_NEAR(p[1].y(), -1.024, 1e-6);
  EXPECT_NEAR(p[2].z(), 0.009, 1e-6);
}

TEST(PointCloudCompression, RoundTripsToOneMillimetreInOrder) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-30.f, 30.f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 2000; ++i) points.emplace_back(u(rng), u(rng), i % 3 == 0 ? 0.f : u(rng) * 0.01f);
  const CompressedPointCloud c = compressPointCloud(points);
  const std::vector<Eigen::Vector3f> back = decompressPointCloud(c);
  ASSERT_EQ(back.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(back[i][k], points[i][k], 0.0005 + 1e-5) << "point " << i;
  // Decoded points are on the 1 mm lattice: encoding them again gives the same words.
  EXPECT_EQ(compressPointCloud(back).point_data, c.point_data);
}

TEST(PointCloudCompression, EncodesAnEmptyCloudAsNoWords) {
  const CompressedPointCloud c = compressPointCloud({});
  EXPECT_EQ(c.num_points, 0);
  EXPECT_TRUE(c.point_data.empty());
  EXPECT_TRUE(decompressPointCloud(c).empty());
}

TEST(PointCloudCompression, RejectsNonFinitePoints) {
  EXPECT_THROW(compressPointCloud({{std::nanf(""), 0.f, 0.f}}), std::invalid_argument);
  EXPECT_THROW(compressPointCloud({{2.0e6f, 0.f, 0.f}}), std::invalid_argument);
}

TEST(PointCloudCompression, RejectsMalformedData) {
  CompressedPointCloud c;
  c.num_points = 1;
  c.point_data = {1, 0, 0};  // header cut short
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
  c.point_data = {5, 0, 0, 0, 1};  // count runs past the data
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
  c.point_data = {1, 0, 0, 0, 1 << 30};  // bits above 29
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
  c.point_data = {1, 0, 0, 0, 1};
  c.num_points = 2;  // total differs
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
  c.num_points = 2000000000;  // absurd count: must not allocate for it
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
  c.point_data = {-1, 0, 0, 0};
  c.num_points = 0;
  EXPECT_THROW(decompressPointCloud(c), std::invalid_argument);
}

}  // namespace
}  // namespace ogm2pgbm
