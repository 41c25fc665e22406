// ROS parameters -> LocalizerConfig (names in the README table; defaults are the config struct's).
#pragma once

#include <ros/node_handle.h>

#include "graph_localizer/localizer_config.h"
#include "graph_localizer/transform_smoother.h"

namespace graph_localizer {

LocalizerConfig readLocalizerConfig(const ros::NodeHandle& pnh);
TransformSmootherOptions readSmootherOptions(const ros::NodeHandle& pnh);

}  // namespace graph_localizer
