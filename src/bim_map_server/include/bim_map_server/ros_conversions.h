// OccupancyMap and storey semantics to ROS messages (the ROS side of the map server).
#pragma once

#include <nav_msgs/OccupancyGrid.h>
#include <visualization_msgs/MarkerArray.h>

#include "bim_map_server/occupancy_map.h"
#include "bim_map_server/storey_set.h"

namespace bim_map_server {

nav_msgs::OccupancyGrid toOccupancyGridMsg(const OccupancyMap& map, const std::string& frame_id, const ros::Time& stamp);

// A grid message back to the ROS-free map (used by consumers of /map and by tests).
OccupancyMap fromOccupancyGridMsg(const nav_msgs::OccupancyGrid& msg);

// Room names as view-facing text at the space centroids, space outlines, door and window footprints.
// Starts with a DELETEALL marker so a storey switch clears the previous storey's labels.
visualization_msgs::MarkerArray toRoomMarkers(const StoreySemantics& semantics, const std::string& frame_id,
                                              const ros::Time& stamp);

}  // namespace bim_map_server
