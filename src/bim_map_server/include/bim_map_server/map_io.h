// Reading and writing map_server maps (yaml + image): the one loader every package uses.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "bim_map_server/occupancy_map.h"

namespace bim_map_server {

// A map file that cannot be used. what() names the file, the problem and what was expected.
class MapLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The contents of a map_server yaml.
struct MapYaml {
  std::string yaml_path;   // as given
  std::string image_path;  // resolved against the yaml's folder
  double resolution = 0.0;
  double origin[3] = {0.0, 0.0, 0.0};
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  MapMode mode = MapMode::kTrinary;
};

// Parses and validates a map_server yaml (image, resolution, origin, negate, occupied_thresh and
// free_thresh required as map_server requires them; mode optional). Throws MapLoadError.
MapYaml readMapYaml(const std::string& yaml_path);

// The largest map loadMapImage accepts: 10^8 cells (e.g. 500 m x 500 m at 5 cm), as the pbstream
// renderer's max_cells. A header declaring more is refused before anything is allocated for it.
constexpr uint64_t kMaxMapCells = 100000000;

// Converts an 8-bit image (grey, grey+alpha, RGB or RGBA, row 0 at the top) to grid values with
// map_server's rules. Throws MapLoadError for other depths.
OccupancyMap loadMapImage(const MapYaml& yaml);

// readMapYaml + loadMapImage.
OccupancyMap loadMap(const std::string& yaml_path);

// Parameters of a written map.
struct MapSaveOptions {
  double occupied_thresh = 0.65;  // written to the yaml; cells >= 65 are saved occupied
  double free_thresh = 0.196;     // cells <= 19 are saved free, the rest unknown
};

// Writes STEM.pgm (free 254, occupied 0, unknown 205) and STEM.yaml (trinary, image by file name),
// each through a temporary file renamed into place, so a failure leaves no partial map behind.
// Throws MapLoadError on I/O errors.
void saveMap(const OccupancyMap& map, const std::string& stem, const MapSaveOptions& options = {});

std::string toString(MapMode mode);

}  // namespace bim_map_server
