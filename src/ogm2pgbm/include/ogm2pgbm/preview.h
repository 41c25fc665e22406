// A picture of what the map builder did: the map, the skeleton, the coverage path and the submaps.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/pipeline.h"

namespace ogm2pgbm {

// BGR image, north up: free white, occupied black, unknown grey; skeleton blue, path from green (start)
// to red (end), node positions dots, submap outlines in alternating colours. Maps smaller than
// `min_size` pixels on their long side are scaled up so lines stay visible.
cv::Mat3b renderPreview(const bim_map_server::OccupancyMap& map, const Ogm2PgbmResult& result, int min_size = 1200);

// Writes a PNG through a temporary file and a rename. Throws std::runtime_error naming the file.
void writePng(const cv::Mat& image, const std::string& path);

}  // namespace ogm2pgbm
