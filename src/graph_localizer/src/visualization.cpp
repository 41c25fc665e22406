#include "graph_localizer/visualization.h"

namespace graph_localizer {

namespace {

visualization_msgs::Marker marker(const std::string& frame, const ros::Time& stamp, const std::string& ns, int id,
                                  int type, double scale, float r, float g, float b, float a = 1.0f) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = scale;
  m.color.r = r;
  m.color.g = g;
  m.color.b = b;
  m.color.a = a;
  return m;
}

geometry_msgs::Point point(const Eigen::Vector2d& p, double z = 0.05) {
  geometry_msgs::Point q;
  q.x = p.x();
  q.y = p.y();
  q.z = z;
  return q;
}

}  // namespace

visualization_msgs::MarkerArray frozenMapMarkers(const FrozenMap& map, const std::string& frame, const ros::Time& stamp) {
  visualization_msgs::MarkerArray out;
  int id = 0;
  for (const auto& s : map.submaps()) {
    auto m = marker(frame, stamp, "frozen_submaps", id++, visualization_msgs::Marker::LINE_STRIP, 0.03, 0.6f, 0.3f, 0.9f, 0.6f);
    const MatchingGrid& g = *s.grid;
    const double w = g.width() * g.resolution(), h = g.height() * g.resolution();
    for (const auto& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h), Eigen::Vector2d(0, h),
                          Eigen::Vector2d(0, 0)})
      m.points.push_back(point(g.gridToWorld() * (g.origin() + c), 0.02));
    out.markers.push_back(m);
  }
  auto nodes = marker(frame, stamp, "frozen_nodes", 0, visualization_msgs::Marker::POINTS, 0.05, 0.6f, 0.3f, 0.9f, 0.8f);
  for (const auto& n : map.nodePoses()) nodes.points.push_back(point(n.translation(), 0.02));
  out.markers.push_back(nodes);
  return out;
}

visualization_msgs::MarkerArray windowMarkers(const GraphLocalizer& loc, const std::string& frame, const ros::Time& stamp,
                                              const std::string& status_text) {
  visualization_msgs::MarkerArray out;
  auto nodes = marker(frame, stamp, "window_nodes", 0, visualization_msgs::Marker::SPHERE_LIST, 0.06, 1.0f, 0.5f, 0.0f);
  auto edges = marker(frame, stamp, "window_odometry", 0, visualization_msgs::Marker::LINE_STRIP, 0.015, 1.0f, 0.5f, 0.0f);
  auto constraints = marker(frame, stamp, "window_constraints", 0, visualization_msgs::Marker::LINE_LIST, 0.005, 0.2f, 0.8f, 0.2f, 0.5f);
  // Scan-to-scan edges, drawn a little above the odometry chain.
  auto relative = marker(frame, stamp, "window_scan_to_scan", 0, visualization_msgs::Marker::LINE_LIST, 0.008, 0.9f, 0.2f, 0.8f, 0.8f);
  const auto& window = loc.window().nodes();
  for (size_t i = 0; i < window.size(); ++i)
    for (const auto& r : window[i].relative) {
      if (r.back < 1 || static_cast<size_t>(r.back) > i) continue;
      relative.points.push_back(point(window[i - r.back].pose.translation(), 0.08));
      relative.points.push_back(point(window[i].pose.translation(), 0.08));
    }
  for (const auto& n : window) {
    nodes.points.push_back(point(n.pose.translation()));
    edges.points.push_back(point(n.pose.translation()));
    for (const auto& c : n.constraints) {
      constraints.points.push_back(point(n.pose.translation()));
      constraints.points.push_back(point(c.submap_pose.translation(), 0.02));
    }
  }
  out.markers.push_back(nodes);
  if (edges.points.size() >= 2) out.markers.push_back(edges);
  if (!constraints.points.empty()) out.markers.push_back(constraints);
  if (!relative.points.empty()) out.markers.push_back(relative);
  auto text = marker(frame, stamp, "status", 0, visualization_msgs::Marker::TEXT_VIEW_FACING, 0.3, 1.0f, 1.0f, 1.0f);
  if (!loc.window().empty()) text.pose.position = point(loc.window().newest().pose.translation(), 1.0);
  text.text = status_text;
  out.markers.push_back(text);
  return out;
}

}  // namespace graph_localizer
