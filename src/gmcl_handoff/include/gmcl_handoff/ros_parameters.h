// ROS parameters of the GMCL nodelet: GmclConfig's fields under their AMCL-style names, plus the
// ROS-only settings (frames, tf, map source). Each name is documented in GmclConfig and README.md.
#pragma once

#include <ros/node_handle.h>

#include <string>

#include "gmcl_handoff/gmcl_config.h"

namespace gmcl_handoff {

struct RosParameters {
  std::string global_frame_id = "map";      // global_frame_id
  std::string odom_frame_id = "odom";       // odom_frame_id
  std::string base_frame_id = "base_link";  // base_frame_id
  double transform_tolerance = 0.1;         // transform_tolerance [s]: map -> odom is post-dated by this
  bool tf_broadcast = true;                 // tf_broadcast: publish map -> odom while GMCL is the active localizer
  bool use_map_topic = true;                // use_map_topic: subscribe `map` (latched); false: call `static_map`
  bool first_map_only = false;              // first_map_only: ignore later maps on `map`
  bool start_global = false;                // global_localization_at_start, or no initial_pose_* set
};

// Reads every parameter from `pnh` (private namespace) into `config`; invalid values are logged and
// replaced by their defaults.
RosParameters readRosParameters(const ros::NodeHandle& pnh, GmclConfig* config);

}  // namespace gmcl_handoff
