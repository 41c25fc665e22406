#include "ogm2pgbm/preview.h"

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <unistd.h>

namespace ogm2pgbm {

cv::Mat3b renderPreview(const bim_map_server::OccupancyMap& map, const Ogm2PgbmResult& result, int min_size) {
  const int scale = std::max(1, (min_size + std::max(map.width, map.height) - 1) / std::max(map.width, map.height));
  cv::Mat3b img(map.height * scale, map.width * scale);
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      const int v = map.at(x, y);
      const cv::Vec3b colour = v < 0 ? cv::Vec3b(190, 190, 190) : (v >= 65 ? cv::Vec3b(0, 0, 0) : cv::Vec3b(255, 255, 255));
      img(cv::Rect(x * scale, (map.height - 1 - y) * scale, scale, scale)).setTo(colour);
    }
  // World -> image pixel (row 0 = top).
  const double c = std::cos(map.origin_yaw), s = std::sin(map.origin_yaw);
  auto px = [&](double wx, double wy) {
    const double dx = wx - map.origin_x, dy = wy - map.origin_y;
    const double gx = (c * dx + s * dy) / map.resolution, gy = (-s * dx + c * dy) / map.resolution;
    return cv::Point(static_cast<int>(gx * scale), static_cast<int>((map.height - gy) * scale));
  };
  // Skeleton on the planning grid.
  const int f = result.planning_factor;
  for (int y = 0; y < result.skeleton.rows; ++y)
    for (int x = 0; x < result.skeleton.cols; ++x)
      if (result.skeleton(y, x)) {
        const cv::Point tl(x * f * scale, (map.height - (y + 1) * f) * scale);
        cv::rectangle(img, cv::Rect(tl, cv::Size(f * scale, f * scale)), cv::Scalar(255, 160, 60), cv::FILLED);
      }
  // Submap outlines (grids are axis-aligned in the map frame for maps we build).
  const cv::Scalar submap_colours[] = {{0, 140, 255}, {200, 0, 200}, {0, 170, 0}, {180, 120, 0}};
  for (size_t k = 0; k < result.map.submaps.size(); ++k) {
    const SubmapGrid& g = result.map.submaps[k].grid;
    if (g.empty()) continue;
    const Rigid3 to_world = result.map.submaps[k].global_pose * result.map.submaps[k].local_pose.inverse();
    const double x0 = g.max_x - g.num_y_cells * g.resolution, y0 = g.max_y - g.num_x_cells * g.resolution;
    std::vector<cv::Point> corners;
    for (const auto& q : {Eigen::Vector3d(x0, y0, 0), Eigen::Vector3d(g.max_x, y0, 0), Eigen::Vector3d(g.max_x, g.max_y, 0),
                          Eigen::Vector3d(x0, g.max_y, 0)}) {
      const Eigen::Vector3d w = to_world * q;
      corners.push_back(px(w.x(), w.y()));
    }
    cv::polylines(img, corners, true, submap_colours[k % 4], std::max(1, scale / 2), cv::LINE_AA);
  }
  // Path, coloured by progress (no line across jumps between free-space parts); nodes as dots.
  const size_t n = result.poses.size();
  size_t seg = 0, node = 0;
  for (size_t i = 0; i < n; ++i) {
    while (seg + 1 < result.segment_starts.size() && result.segment_starts[seg + 1] <= i) ++seg;
    const double t = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
    const cv::Scalar colour(0, 255 * (1.0 - t), 255 * t);
    const cv::Point p = px(result.poses[i].x, result.poses[i].y);
    const bool segment_start = seg < result.segment_starts.size() && result.segment_starts[seg] == i;
    if (i > 0 && !segment_start)
      cv::line(img, px(result.poses[i - 1].x, result.poses[i - 1].y), p, colour, std::max(1, scale / 2), cv::LINE_AA);
    while (node < result.node_poses.size() && result.node_poses[node] < i) ++node;
    if (node < result.node_poses.size() && result.node_poses[node] == i)
      cv::circle(img, p, std::max(1, scale), colour, cv::FILLED, cv::LINE_AA);
  }
  const std::string caption = std::to_string(result.map.submaps.size()) + " submaps, " +
                              std::to_string(result.map.nodes.size()) + " nodes, path " +
                              std::to_string(static_cast<int>(result.path_length)) + " m";
  cv::putText(img, caption, cv::Point(10, 30), cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(40, 40, 40), 2, cv::LINE_AA);
  return img;
}

void writePng(const cv::Mat& image, const std::string& path) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid()) + ".png";
  if (!cv::imwrite(tmp, image)) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "'");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + ec.message());
  }
}

}  // namespace ogm2pgbm
