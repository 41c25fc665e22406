#include "bim_map_server/ros_conversions.h"

#include <cmath>

namespace bim_map_server {

nav_msgs::OccupancyGrid toOccupancyGridMsg(const OccupancyMap& map, const std::string& frame_id, const ros::Time& stamp) {
  nav_msgs::OccupancyGrid msg;
  msg.header.frame_id = frame_id;
  msg.header.stamp = stamp;
  msg.info.map_load_time = stamp;
  msg.info.resolution = static_cast<float>(map.resolution);
  msg.info.width = static_cast<uint32_t>(map.width);
  msg.info.height = static_cast<uint32_t>(map.height);
  msg.info.origin.position.x = map.origin_x;
  msg.info.origin.position.y = map.origin_y;
  msg.info.origin.orientation.z = std::sin(map.origin_yaw / 2.0);
  msg.info.origin.orientation.w = std::cos(map.origin_yaw / 2.0);
  msg.data = map.data;
  return msg;
}

OccupancyMap fromOccupancyGridMsg(const nav_msgs::OccupancyGrid& msg) {
  OccupancyMap map;
  map.resolution = msg.info.resolution;
  map.width = static_cast<int>(msg.info.width);
  map.height = static_cast<int>(msg.info.height);
  map.origin_x = msg.info.origin.position.x;
  map.origin_y = msg.info.origin.position.y;
  const auto& q = msg.info.origin.orientation;
  map.origin_yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  map.data = msg.data;
  return map;
}

namespace {

visualization_msgs::Marker outline(const SemanticElement& e, const std::string& ns, int id, float r, float g, float b,
                                   double width) {
  visualization_msgs::Marker m;
  m.ns = ns;
  m.id = id;
  m.type = visualization_msgs::Marker::LINE_STRIP;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = width;
  m.color.r = r;
  m.color.g = g;
  m.color.b = b;
  m.color.a = 0.9f;
  for (const auto& p : e.polygon) {
    geometry_msgs::Point pt;
    pt.x = p[0];
    pt.y = p[1];
    pt.z = 0.02;
    m.points.push_back(pt);
  }
  if (!m.points.empty()) m.points.push_back(m.points.front());
  return m;
}

}  // namespace

visualization_msgs::MarkerArray toRoomMarkers(const StoreySemantics& semantics, const std::string& frame_id,
                                              const ros::Time& stamp) {
  visualization_msgs::MarkerArray out;
  visualization_msgs::Marker clear;
  clear.action = visualization_msgs::Marker::DELETEALL;
  out.markers.push_back(clear);
  int id = 0;
  for (const auto& s : semantics.spaces) {
    visualization_msgs::Marker text;
    text.ns = "room_names";
    text.id = id++;
    text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    text.action = visualization_msgs::Marker::ADD;
    text.pose.position.x = s.centroid[0];
    text.pose.position.y = s.centroid[1];
    text.pose.position.z = 0.5;
    text.pose.orientation.w = 1.0;
    text.scale.z = 0.35;  // letter height [m]
    text.color.r = text.color.g = 0.1f;
    text.color.b = 0.6f;
    text.color.a = 1.0f;
    text.text = s.label().empty() ? s.guid : s.label();
    out.markers.push_back(text);
    if (s.polygon.size() >= 3) out.markers.push_back(outline(s, "room_outlines", id++, 0.2f, 0.4f, 1.0f, 0.03));
  }
  for (const auto& d : semantics.doors)
    if (d.polygon.size() >= 2) out.markers.push_back(outline(d, "doors", id++, 0.1f, 0.7f, 0.1f, 0.05));
  for (const auto& w : semantics.windows)
    if (w.polygon.size() >= 2) out.markers.push_back(outline(w, "windows", id++, 0.0f, 0.8f, 0.9f, 0.05));
  for (auto& m : out.markers) {
    m.header.frame_id = frame_id;
    m.header.stamp = stamp;
  }
  return out;
}

}  // namespace bim_map_server
