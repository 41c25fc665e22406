// Tells the building's inside free space from the outside in an occupancy grid.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "bim_map_server/occupancy_map.h"

namespace ogm2pgbm {

struct FreeSpaceOptions {
  int free_max = 19;        // grid values 0..free_max are free (trinary maps hold 0)
  int occupied_min = 65;    // grid values >= occupied_min are occupied
  // Only used when free space touches the map border (a map that is white outside): openings up to this
  // width [m] (doors, gaps in a scanned wall) are closed before flooding the outside from the border.
  double max_gap = 1.5;
  double min_component_area = 0.2;  // m²; smaller inside free specks are ignored
};

// Masks in grid orientation (row = grid y, bottom row first), 255 = set.
struct FreeSpace {
  cv::Mat1b inside;    // free and inside the building: what the robot can reach
  cv::Mat1b occupied;
  size_t free_cells = 0;          // all free cells of the map
  size_t inside_cells = 0;
  size_t outside_free_cells = 0;  // free cells classified outside (the map was white outside)
  int num_components = 0;         // connected inside components (rooms behind closed doors count apart)
  bool touched_border = false;    // free space reached the map border
  std::string warning;            // non-empty when the input needed repair
};

// Computes the inside free space: free cells not connected to the map border. When free space does touch
// the border, gaps up to max_gap are closed first so the interior behind open doors stays inside.
class FreeSpaceMask {
 public:
  explicit FreeSpaceMask(const FreeSpaceOptions& options = {}) : options_(options) {}
  FreeSpace compute(const bim_map_server::OccupancyMap& map) const;

 private:
  FreeSpaceOptions options_;
};

}  // namespace ogm2pgbm
