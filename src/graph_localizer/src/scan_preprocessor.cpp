#include "graph_localizer/scan_preprocessor.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ogm2pgbm/ray_caster.h"

namespace graph_localizer {

std::vector<Eigen::Vector2d> ScanPreprocessor::process(const std::vector<float>& ranges, double angle_min,
                                                       double angle_increment, double range_min, double range_max,
                                                       const Pose2& laser_in_base, ScanStats* stats,
                                                       const SweepMotion* sweep) const {
  ScanStats s;
  s.beams = ranges.size();
  // A beam layout no laser has (a driver bug, a corrupted message) would put every point at a wrong angle.
  const std::string layout = ogm2pgbm::beamLayoutProblem(angle_min, angle_increment, ranges.size());
  if (!layout.empty()) {
    std::ostringstream why;
    why << layout << " (angle_min " << angle_min << ", angle_increment " << angle_increment << ", " << ranges.size()
        << " beams)";
    s.bad_geometry = why.str();
    if (stats) *stats = s;
    return {};
  }
  const double lo = std::max(options_.min_range, std::isfinite(range_min) ? range_min : 0.0);
  const double hi = std::min(options_.max_range, std::isfinite(range_max) && range_max > 0 ? range_max : options_.max_range);
  const bool deskew = options_.deskew && sweep != nullptr;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(ranges.size());
  for (size_t i = 0; i < ranges.size(); ++i) {
    const double r = ranges[i];
    if (!std::isfinite(r) || r <= 0.0) {
      ++s.invalid;
      continue;
    }
    if (r < lo || r > hi) {
      ++s.out_of_range;
      continue;
    }
    const double a = angle_min + i * angle_increment;
    Eigen::Vector2d p = laser_in_base * Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
    if (deskew) {
      // Where the robot was when this beam was measured (the motion interpolated over the sweep).
      const double f = ranges.size() > 1 ? static_cast<double>(i) / static_cast<double>(ranges.size() - 1) : 0.0;
      const Pose2 at(f * sweep->motion.x, f * sweep->motion.y, f * sweep->motion.yaw);
      p = at * p;
    }
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f));
  }
  std::vector<Eigen::Vector2d> out;
  if (!cloud->empty()) {
    pcl::PointCloud<pcl::PointXYZ> filtered;
    if (options_.voxel_filter_size > 0.0) {
      pcl::VoxelGrid<pcl::PointXYZ> voxel;
      voxel.setInputCloud(cloud);
      const float v = static_cast<float>(options_.voxel_filter_size);
      voxel.setLeafSize(v, v, 1.0f);
      voxel.filter(filtered);
    } else {
      filtered = *cloud;
    }
    // VoxelGrid orders points by voxel index; sort by bearing so thinning keeps an even angular spread.
    std::vector<std::pair<double, Eigen::Vector2d>> by_bearing;
    by_bearing.reserve(filtered.size());
    for (const auto& p : filtered) by_bearing.emplace_back(std::atan2(p.y, p.x), Eigen::Vector2d(p.x, p.y));
    std::sort(by_bearing.begin(), by_bearing.end(), [](const auto& a, const auto& b) {
      if (a.first != b.first) return a.first < b.first;
      return a.second.squaredNorm() < b.second.squaredNorm();
    });
    std::vector<Eigen::Vector2d> pts;
    pts.reserve(by_bearing.size());
    for (const auto& bp : by_bearing) pts.push_back(bp.second);
    const size_t n = pts.size(), m = static_cast<size_t>(std::max(1, options_.max_points));
    if (n <= m) {
      out = std::move(pts);
    } else {
      out.reserve(m);
      for (size_t k = 0; k < m; ++k) out.push_back(pts[k * n / m]);
    }
  }
  s.points = out.size();
  if (stats) *stats = s;
  return out;
}

}  // namespace graph_localizer
