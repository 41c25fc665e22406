#include "bim_map_server/storey_set.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace bim_map_server {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& problem) {
  throw MapLoadError("'" + file + "': " + problem);
}

std::string resolve(const std::string& base_file, const std::string& name) {
  if (name.empty()) return name;
  fs::path p(name);
  if (p.is_relative()) p = fs::path(base_file).parent_path() / p;
  return p.lexically_normal().string();
}

}  // namespace

int StoreySet::find(const std::string& key) const {
  for (size_t i = 0; i < storeys.size(); ++i)
    if (storeys[i].id == key || storeys[i].name == key) return static_cast<int>(i);
  return -1;
}

int StoreySet::defaultStorey() const {
  int best = -1;
  for (size_t i = 0; i < storeys.size(); ++i)
    if (best < 0 || std::abs(storeys[i].elevation) < std::abs(storeys[best].elevation) - 1e-9)
      best = static_cast<int>(i);
  return best;
}

std::string StoreySet::listing() const {
  std::string out;
  for (const auto& s : storeys) out += (out.empty() ? "" : ", ") + s.name + " (" + s.id + ")";
  return out;
}

StoreySet loadStoreySet(const std::string& index_path) {
  std::error_code ec;
  if (!fs::is_regular_file(index_path, ec)) fail(index_path, "storey index not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(index_path);
  } catch (const YAML::Exception& e) {
    fail(index_path, std::string("not valid YAML: ") + e.what());
  }
  const YAML::Node list = root["storeys"];
  if (!root.IsMap() || !list || !list.IsSequence() || list.size() == 0)
    fail(index_path, "expected an ifc2ogm storey index with a non-empty 'storeys' list");
  StoreySet set;
  set.index_path = index_path;
  try {
    set.model = root["model"] ? root["model"].as<std::string>() : fs::path(index_path).stem().string();
    for (const auto& n : list) {
      StoreyInfo s;
      if (!n["map"]) fail(index_path, "a storey entry has no 'map'");
      s.map_yaml = resolve(index_path, n["map"].as<std::string>());
      s.name = n["name"] ? n["name"].as<std::string>() : fs::path(s.map_yaml).stem().string();
      s.id = n["id"] ? n["id"].as<std::string>() : s.name;
      s.elevation = n["elevation"] ? n["elevation"].as<double>() : 0.0;
      // A NaN would also break the sort by elevation below.
      if (!std::isfinite(s.elevation)) fail(index_path, "storey '" + s.id + "' has a non-finite elevation");
      if (n["semantics"]) s.semantics_json = resolve(index_path, n["semantics"].as<std::string>());
      set.storeys.push_back(s);
    }
  } catch (const YAML::Exception& e) {
    fail(index_path, std::string("malformed storey entry: ") + e.what());
  }
  std::stable_sort(set.storeys.begin(), set.storeys.end(),
                   [](const StoreyInfo& a, const StoreyInfo& b) { return a.elevation < b.elevation; });
  return set;
}

StoreySet singleMapStoreySet(const std::string& map_yaml) {
  StoreySet set;
  set.index_path = map_yaml;
  StoreyInfo s;
  s.map_yaml = map_yaml;
  s.name = s.id = fs::path(map_yaml).stem().string();
  set.model = s.name;
  // ifc2ogm writes the sidecar next to the map: <stem>.json.
  const fs::path sidecar = fs::path(map_yaml).replace_extension(".json");
  std::error_code ec;
  if (fs::is_regular_file(sidecar, ec)) s.semantics_json = sidecar.string();
  set.storeys.push_back(s);
  return set;
}

namespace {

std::vector<SemanticElement> readElements(const nlohmann::json& root, const char* key, const char* type) {
  std::vector<SemanticElement> out;
  if (!root.contains(key) || !root[key].is_array()) return out;
  for (const auto& j : root[key]) {
    SemanticElement e;
    e.type = j.value("type", std::string(type));
    e.guid = j.value("guid", std::string());
    if (j.contains("name") && j["name"].is_string()) e.name = j["name"].get<std::string>();
    if (j.contains("long_name") && j["long_name"].is_string()) e.long_name = j["long_name"].get<std::string>();
    if (j.contains("centroid") && j["centroid"].is_array() && j["centroid"].size() == 2)
      e.centroid = {j["centroid"][0].get<double>(), j["centroid"][1].get<double>()};
    if (j.contains("polygon") && j["polygon"].is_array())
      for (const auto& p : j["polygon"])
        if (p.is_array() && p.size() >= 2) e.polygon.push_back({p[0].get<double>(), p[1].get<double>()});
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace

StoreySemantics loadSemantics(const std::string& json_path) {
  std::ifstream in(json_path);
  if (!in) fail(json_path, "semantic sidecar not found");
  StoreySemantics s;
  try {
    const nlohmann::json root = nlohmann::json::parse(in);
    if (!root.is_object()) fail(json_path, "expected a JSON object (ifc2ogm sidecar)");
    if (root.contains("storey") && root["storey"].is_object()) {
      s.storey_name = root["storey"].value("name", std::string());
      s.elevation = root["storey"].value("elevation", 0.0);
    }
    s.spaces = readElements(root, "spaces", "IfcSpace");
    s.doors = readElements(root, "doors", "IfcDoor");
    s.windows = readElements(root, "windows", "IfcWindow");
  } catch (const nlohmann::json::exception& e) {
    fail(json_path, std::string("malformed sidecar JSON: ") + e.what());
  }
  return s;
}

}  // namespace bim_map_server
