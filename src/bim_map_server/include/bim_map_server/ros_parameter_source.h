// A node's private ROS namespace as a ParameterSource (the nodelets' side of the shared config readers).
#pragma once

#include <ros/node_handle.h>

#include "bim_map_server/parameter_source.h"

namespace bim_map_server {

class RosParameterSource : public ParameterSource {
 public:
  explicit RosParameterSource(const ros::NodeHandle& pnh) : pnh_(pnh) {}
  bool has(const std::string& name) const override { return pnh_.hasParam(name); }
  void get(const std::string& name, bool* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, int* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, double* v) const override { pnh_.param(name, *v, *v); }
  void get(const std::string& name, std::string* v) const override { pnh_.param(name, *v, *v); }

 private:
  const ros::NodeHandle& pnh_;
};

}  // namespace bim_map_server
