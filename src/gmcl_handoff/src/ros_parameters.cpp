#include "gmcl_handoff/ros_parameters.h"

#include <ros/console.h>

#include "gmcl_handoff/config_reader.h"

namespace gmcl_handoff {

namespace {

// The nodelet's private namespace as a parameter source.
class RosSource : public ParameterSource {
 public:
  explicit RosSource(const ros::NodeHandle& pnh) : pnh_(pnh) {}
  bool has(const std::string& name) const override { return pnh_.hasParam(name); }
  void get(const std::string& name, bool* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, int* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, double* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, std::string* v) const override { pnh_.param(name, *v, *v); }

 private:
  const ros::NodeHandle& pnh_;
};

}  // namespace

RosParameters readRosParameters(const ros::NodeHandle& pnh, GmclConfig* c) {
  const RosSource s(pnh);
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
