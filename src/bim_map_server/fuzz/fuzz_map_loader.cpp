// libFuzzer target: the map_server map loader (yaml + image) on hostile bytes. The contract under test:
// any input gives a map or a MapLoadError naming the yaml, never a crash, a leak, a hang or an allocation
// driven by a declared size.
//
// Input: the yaml text, a NUL byte, then the image file's bytes. Both are written to a scratch folder as
// map.yaml and map.pgm (decoders go by content, not by name) and loaded as a map_server map. A yaml whose
// `image` names another file is parsed but its image is not loaded: the fuzzer must not read the machine's
// files. Seeds in src/bim_map_server/fuzz/corpus/; run by scripts/fuzz.sh.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "bim_map_server/map_io.h"

namespace {

namespace fs = std::filesystem;

// A scratch folder per fuzzing process (libFuzzer's -fork/-jobs run several), removed at exit.
struct ScratchDir {
  fs::path path;
  ScratchDir() {
    std::string tmpl = (fs::temp_directory_path() / "fuzz_map_loader_XXXXXX").string();
    if (!::mkdtemp(&tmpl[0])) std::abort();
    path = tmpl;
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void writeFile(const fs::path& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) std::abort();
}

bool namesFile(const bim_map_server::MapLoadError& e, const std::string& path) {
  return std::string(e.what()).find("'" + path + "'") != std::string::npos;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static ScratchDir dir;
  const uint8_t* nul = static_cast<const uint8_t*>(std::memchr(data, 0, size));
  const size_t yaml_size = nul ? static_cast<size_t>(nul - data) : size;
  const uint8_t* image = nul ? nul + 1 : data + size;
  const std::string yaml_path = (dir.path / "map.yaml").string();
  const std::string image_path = (dir.path / "map.pgm").string();
  writeFile(yaml_path, data, yaml_size);
  writeFile(image_path, image, static_cast<size_t>(data + size - image));

  bim_map_server::MapYaml yaml;
  try {
    yaml = bim_map_server::readMapYaml(yaml_path);
  } catch (const bim_map_server::MapLoadError& e) {
    if (!namesFile(e, yaml_path)) __builtin_trap();  // the documented refusal must name the yaml
    return 0;
  }
  if (yaml.image_path != image_path) return 0;
  try {
    const bim_map_server::OccupancyMap map = bim_map_server::loadMapImage(yaml);
    if (map.empty() || map.data.size() != static_cast<size_t>(map.width) * static_cast<size_t>(map.height))
      __builtin_trap();  // a loaded map is never empty or inconsistent
  } catch (const bim_map_server::MapLoadError& e) {
    if (!namesFile(e, yaml_path)) __builtin_trap();
  }
  return 0;
}
