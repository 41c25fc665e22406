#include "gmcl_handoff/ros_parameters.h"

#include <ros/console.h>

#include "bim_map_server/ros_parameter_source.h"
#include "gmcl_handoff/config_reader.h"

namespace gmcl_handoff {

RosParameters readRosParameters(const ros::NodeHandle& pnh, GmclConfig* c) {
  const bim_map_server::RosParameterSource s(pnh);
  RosParameters r;
  s.get("global_frame_id", &r.global_frame_id);
  s.get("odom_frame_id", &r.odom_frame_id);
  s.get("base_frame_id", &r.base_frame_id);
  s.get("transform_tolerance", &r.transform_tolerance);
  s.get("tf_broadcast", &r.tf_broadcast);
  s.get("use_map_topic", &r.use_map_topic);
  s.get("first_map_only", &r.first_map_only);
  r.start_global = readGmclConfig(s, c, [](const std::string& m) { ROS_ERROR_STREAM("gmcl: " << m); });
  return r;
}

}  // namespace gmcl_handoff
