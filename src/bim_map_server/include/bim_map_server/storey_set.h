// The storeys of a building as written by ifc2ogm (the `<model>.storeys.yaml` index) and the semantic
// sidecar of each storey map (rooms, doors, windows).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bim_map_server/map_io.h"

namespace bim_map_server {

// One storey: its map and where its semantics are. Paths are resolved against the index's folder.
struct StoreyInfo {
  std::string name;        // as in the IFC model
  std::string id;          // file-name-safe id
  double elevation = 0.0;  // m, world z of the storey
  std::string map_yaml;
  std::string semantics_json;  // empty when the index has none
};

// All storeys of one building, sorted by elevation, sharing one map frame.
struct StoreySet {
  std::string index_path;
  std::string model;
  std::vector<StoreyInfo> storeys;

  // Index of the storey whose name or id equals `key`, or -1.
  int find(const std::string& key) const;
  // The storey a robot most likely starts on: elevation closest to 0 (the lower one on ties).
  int defaultStorey() const;
  // "name (id)" of all storeys, for error messages.
  std::string listing() const;
};

// Reads `<model>.storeys.yaml`. Throws MapLoadError naming the file and the problem.
StoreySet loadStoreySet(const std::string& index_path);

// A storey set of one plain map_server yaml (no index): one storey named after the file.
StoreySet singleMapStoreySet(const std::string& map_yaml);

// A named element of the storey (IfcSpace, IfcDoor, IfcWindow) in map coordinates.
struct SemanticElement {
  std::string type;  // IfcSpace, IfcDoor, IfcWindow
  std::string guid;
  std::string name;
  std::string long_name;  // IfcSpace.LongName, empty when absent
  std::array<double, 2> centroid{{0.0, 0.0}};
  std::vector<std::array<double, 2>> polygon;

  // What a person calls it: the long name when there is one, else the name.
  const std::string& label() const { return long_name.empty() ? name : long_name; }
};

struct StoreySemantics {
  std::string storey_name;
  double elevation = 0.0;
  std::vector<SemanticElement> spaces, doors, windows;
};

// Reads an ifc2ogm sidecar (`<model>_<storey>.json`). Throws MapLoadError naming the file.
StoreySemantics loadSemantics(const std::string& json_path);

}  // namespace bim_map_server
