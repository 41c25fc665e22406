// Reads GmclConfig's fields under their ROS parameter names (AMCL's where the concept is the same) from any
// key -> value source: the nodelet's private ROS namespace, or `name=value` pairs of the offline tools.
// The one table of parameter names; README.md documents each.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "bim_map_server/parameter_source.h"
#include "gmcl_handoff/gmcl_config.h"

namespace gmcl_handoff {

using bim_map_server::KeyValueSource;
using bim_map_server::ParameterSource;

// Reads every filter parameter from `source` into `config` (fields not set keep their values). A value
// outside its range is reported through `error` and replaced by the default. Returns whether the filter
// should start with a global localization: global_localization_at_start, or no initial_pose_* given.
bool readGmclConfig(const ParameterSource& source, GmclConfig* config,
                    const std::function<void(const std::string&)>& error);

}  // namespace gmcl_handoff
