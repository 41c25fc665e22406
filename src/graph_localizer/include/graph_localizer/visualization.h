// rviz markers of the localizer: frozen submaps and map nodes, the sliding window and its constraints.
#pragma once

#include <visualization_msgs/MarkerArray.h>

#include "graph_localizer/graph_localizer.h"

namespace graph_localizer {

// The frozen map's submap outlines and trajectory nodes (published once, latched).
visualization_msgs::MarkerArray frozenMapMarkers(const FrozenMap& map, const std::string& frame, const ros::Time& stamp);
// The window's nodes and their constraints to submap origins, and a status text above the robot.
visualization_msgs::MarkerArray windowMarkers(const GraphLocalizer& localizer, const std::string& frame,
                                              const ros::Time& stamp, const std::string& status_text);

}  // namespace graph_localizer
