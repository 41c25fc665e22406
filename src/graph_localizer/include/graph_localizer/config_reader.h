// Parameters -> LocalizerConfig and TransformSmootherOptions, from any parameter source: the nodelet's private
// ROS namespace or the replay tool's `name=value` pairs. The one table of names (README.md documents each);
// defaults are the config structs'.
#pragma once

#include "bim_map_server/parameter_source.h"
#include "graph_localizer/localizer_config.h"
#include "graph_localizer/transform_smoother.h"

namespace graph_localizer {

LocalizerConfig readLocalizerConfig(const bim_map_server::ParameterSource& source);
TransformSmootherOptions readSmootherOptions(const bim_map_server::ParameterSource& source);

}  // namespace graph_localizer
