#include "bim_map_server/map_io.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <unistd.h>

#include "image_header.h"

namespace bim_map_server {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& problem) {
  throw MapLoadError("map '" + file + "': " + problem);
}

double requireNumber(const YAML::Node& root, const char* key, const std::string& file) {
  const YAML::Node n = root[key];
  if (!n) fail(file, std::string("missing key '") + key + "' (map_server yaml needs image, resolution, "
                     "origin, negate, occupied_thresh, free_thresh)");
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(file, std::string("'") + key + "' must be a number");
  }
  if (!std::isfinite(v)) fail(file, std::string("'") + key + "' is not finite");
  return v;
}

// Checks the size an image's header declares against the file and the cell limit before the image is
// decoded: OpenCV allocates for the declared size first (up to 2^30 pixels, 8 GiB for 16-bit RGBA), so a
// truncated file or a header declaring far more pixels than the file can hold, even compressed, is refused
// here, with a message saying so.
void checkDeclaredSize(const std::string& yaml_path, const std::string& image_path) {
  ImageHeader h;
  try {
    h = readImageHeader(image_path);
  } catch (const std::invalid_argument& e) {
    fail(yaml_path, "image '" + image_path + "' cannot be decoded: it " + e.what() + " (map_server maps are 8-bit pgm or png)");
  }
  char bytes[64];
  std::snprintf(bytes, sizeof bytes, "%.0f", h.pixel_bytes);
  const std::string declared = "its header declares " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                               " pixels (" + bytes + " bytes)";
  if (h.width == 0 || h.height == 0 || h.pixel_bytes > static_cast<double>(h.data_bytes) * h.max_ratio) {
    std::string problem = "image '" + image_path + "' is truncated or inconsistent: " + declared +
                          " but the file holds " + std::to_string(h.data_bytes) + " bytes of pixel data";
    if (h.max_ratio > 1.0)
      problem += " (a " + h.format + " holds at most " + std::to_string(static_cast<int>(h.max_ratio)) +
                 " times that)";
    fail(yaml_path, problem);
  }
  if (static_cast<double>(h.width) * static_cast<double>(h.height) > static_cast<double>(kMaxMapCells))
    fail(yaml_path, "image '" + image_path + "' is too large: " + declared + ", more than the " +
                        std::to_string(kMaxMapCells) + " cells a map may have");
}

}  // namespace

std::string toString(MapMode mode) {
  switch (mode) {
    case MapMode::kTrinary: return "trinary";
    case MapMode::kScale: return "scale";
    case MapMode::kRaw: return "raw";
  }
  return "trinary";
}

MapYaml readMapYaml(const std::string& yaml_path) {
  MapYaml y;
  y.yaml_path = yaml_path;
  std::error_code ec;
  if (!fs::is_regular_file(yaml_path, ec)) fail(yaml_path, "file not found (expected a map_server .yaml)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path);
  } catch (const YAML::Exception& e) {
    fail(yaml_path, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) fail(yaml_path, "expected a YAML mapping with image, resolution, origin, ...");

  const YAML::Node image = root["image"];
  if (!image) fail(yaml_path, "missing key 'image'");
  std::string image_name;
  try {
    image_name = image.as<std::string>();
  } catch (const YAML::Exception&) {
    fail(yaml_path, "'image' must be a file name");
  }
  if (image_name.empty()) fail(yaml_path, "'image' is empty");
  fs::path ip(image_name);
  if (ip.is_relative()) ip = fs::path(yaml_path).parent_path() / ip;
  y.image_path = ip.lexically_normal().string();

  y.resolution = requireNumber(root, "resolution", yaml_path);
  if (y.resolution <= 0.0) fail(yaml_path, "'resolution' must be > 0 (metres per cell)");

  const YAML::Node origin = root["origin"];
  if (!origin) fail(yaml_path, "missing key 'origin' ([x, y, yaw])");
  if (!origin.IsSequence() || origin.size() != 3) fail(yaml_path, "'origin' must be a list [x, y, yaw]");
  for (int i = 0; i < 3; ++i) {
    try {
      y.origin[i] = origin[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(yaml_path, "'origin' must hold three numbers");
    }
    if (!std::isfinite(y.origin[i])) fail(yaml_path, "'origin' is not finite");
  }

  const YAML::Node negate = root["negate"];
  if (!negate) fail(yaml_path, "missing key 'negate' (0 or 1)");
  try {
    y.negate = negate.as<int>() != 0;
  } catch (const YAML::Exception&) {
    try {
      y.negate = negate.as<bool>();
    } catch (const YAML::Exception&) {
      fail(yaml_path, "'negate' must be 0 or 1");
    }
  }
  y.occupied_thresh = requireNumber(root, "occupied_thresh", yaml_path);
  y.free_thresh = requireNumber(root, "free_thresh", yaml_path);
  if (y.free_thresh < 0.0 || y.occupied_thresh > 1.0 || y.free_thresh >= y.occupied_thresh)
    fail(yaml_path, "thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1");

  if (const YAML::Node mode = root["mode"]) {
    std::string m;
    try {
      m = mode.as<std::string>();
    } catch (const YAML::Exception&) {
      fail(yaml_path, "'mode' must be trinary, scale or raw");
    }
    if (m == "trinary") y.mode = MapMode::kTrinary;
    else if (m == "scale") y.mode = MapMode::kScale;
    else if (m == "raw") y.mode = MapMode::kRaw;
    else fail(yaml_path, "unknown mode '" + m + "' (expected trinary, scale or raw)");
  }
  return y;
}

OccupancyMap loadMapImage(const MapYaml& yaml) {
  std::error_code ec;
  if (!fs::is_regular_file(yaml.image_path, ec))
    fail(yaml.yaml_path, "image '" + yaml.image_path + "' not found");
  checkDeclaredSize(yaml.yaml_path, yaml.image_path);
  cv::Mat img;
  try {
    img = cv::imread(yaml.image_path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {  // e.g. a PNG header declaring more pixels than OpenCV's limit
    fail(yaml.yaml_path, "image '" + yaml.image_path + "' cannot be decoded: " + e.err);
  }
  if (img.empty())
    fail(yaml.yaml_path, "image '" + yaml.image_path + "' cannot be decoded (expected an 8-bit pgm/png/bmp)");
  if (img.depth() != CV_8U)
    fail(yaml.yaml_path, "image '" + yaml.image_path + "' has " + std::to_string(img.elemSize1() * 8) +
                             "-bit samples; map_server maps are 8-bit");
  const int channels = img.channels();
  if (channels != 1 && channels != 2 && channels != 3 && channels != 4)
    fail(yaml.yaml_path, "image '" + yaml.image_path + "' has an unsupported channel count");

  OccupancyMap map(img.cols, img.rows, yaml.resolution, yaml.origin[0], yaml.origin[1]);
  map.origin_yaw = yaml.origin[2];
  const bool has_alpha = channels == 2 || channels == 4;
  // Like map_server: in trinary mode the alpha channel is averaged with the colour, otherwise it only
  // marks fully transparent pixels unknown.
  const int avg_channels = (yaml.mode == MapMode::kTrinary || !has_alpha) ? channels : channels - 1;
  for (int row = 0; row < img.rows; ++row) {
    const uint8_t* p = img.ptr<uint8_t>(row);
    const int y = img.rows - 1 - row;  // image row 0 is the top of the map
    for (int x = 0; x < img.cols; ++x, p += channels) {
      int sum = 0;
      for (int k = 0; k < avg_channels; ++k) sum += p[k];
      double value = static_cast<double>(sum) / avg_channels;
      const int alpha = has_alpha ? p[channels - 1] : 255;
      if (yaml.negate) value = 255.0 - value;
      int8_t cell;
      if (yaml.mode == MapMode::kRaw) {
        cell = static_cast<int8_t>(static_cast<int>(value));
      } else {
        const double occ = (255.0 - value) / 255.0;
        if (occ > yaml.occupied_thresh) cell = kOccupied;
        else if (occ < yaml.free_thresh) cell = kFree;
        else if (yaml.mode == MapMode::kTrinary || alpha == 0) cell = kUnknown;
        else cell = static_cast<int8_t>(1 + 98 * (occ - yaml.free_thresh) / (yaml.occupied_thresh - yaml.free_thresh));
      }
      map.at(x, y) = cell;
    }
  }
  return map;
}

OccupancyMap loadMap(const std::string& yaml_path) { return loadMapImage(readMapYaml(yaml_path)); }

namespace {

// Writes `content` to `path` through a temporary file in the same folder and a rename.
void writeAtomically(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw MapLoadError("cannot write '" + tmp + "'");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw MapLoadError("write to '" + tmp + "' failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw MapLoadError("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
  }
}

}  // namespace

void saveMap(const OccupancyMap& map, const std::string& stem, const MapSaveOptions& options) {
  if (map.empty() || map.data.size() != static_cast<size_t>(map.width) * map.height)
    throw MapLoadError("cannot save '" + stem + "': the map is empty or inconsistent");
  const int occ_threshold = static_cast<int>(std::lround(options.occupied_thresh * 100.0));
  const int free_threshold = static_cast<int>(std::floor(options.free_thresh * 100.0));
  std::string pgm = "P5\n" + std::to_string(map.width) + " " + std::to_string(map.height) + "\n255\n";
  const size_t header = pgm.size();
  pgm.resize(header + map.data.size());
  for (int y = 0; y < map.height; ++y) {
    char* out = &pgm[header + static_cast<size_t>(map.height - 1 - y) * map.width];
    for (int x = 0; x < map.width; ++x) {
      const int v = map.at(x, y);
      uint8_t px = 205;
      if (v >= 0 && v <= free_threshold) px = 254;
      else if (v >= occ_threshold) px = 0;
      out[x] = static_cast<char>(px);
    }
  }
  const std::string pgm_path = stem + ".pgm";
  std::ostringstream yaml;
  yaml.precision(10);
  yaml << "image: " << fs::path(pgm_path).filename().string() << "\n"
       << "resolution: " << map.resolution << "\n"
       << "origin: [" << map.origin_x << ", " << map.origin_y << ", " << map.origin_yaw << "]\n"
       << "negate: 0\n"
       << "occupied_thresh: " << options.occupied_thresh << "\n"
       << "free_thresh: " << options.free_thresh << "\n"
       << "mode: trinary\n";
  writeAtomically(pgm_path, pgm);
  writeAtomically(stem + ".yaml", yaml.str());
}

}  // namespace bim_map_server
