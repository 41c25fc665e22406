// pbstream_to_ogm: renders a Cartographer .pbstream's submaps into a map_server map (STEM.pgm + STEM.yaml).
//
//   rosrun ogm2pgbm pbstream_to_ogm IN.pbstream --out STEM [--resolution R] [--include-unfinished]
//                                   [--painting ours|cartographer] [--compare MAP.yaml]
//
// --painting cartographer renders as cartographer_pbstream_to_ros_map does (unfinished submaps included, bilinear
// resampling), then classifies with map_server's thresholds (0.65 / 0.196); --compare prints how Cartographer's
// painting of the pbstream agrees with a map_server map in the same frame (wall faces painted occupied, free cells
// painted free), at the map's own cells or, with --resolution R, painted at R as `-resolution R` would.
//
// Exit codes: 0 written, 2 bad arguments or unusable input (one error line; nothing written).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/submap_renderer.h"

namespace {

int usage(const std::string& problem) {
  std::cerr << "pbstream_to_ogm: " << problem << "\n"
            << "usage: pbstream_to_ogm IN.pbstream --out STEM [--resolution R] [--include-unfinished]\n"
            << "                       [--painting ours|cartographer] [--compare MAP.yaml]\n";
  return 2;
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string in, stem, compare;
  ogm2pgbm::SubmapRenderOptions render;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      stem = argv[++i];
    } else if (a == "--resolution" && i + 1 < argc) {
      char* end = nullptr;
      render.resolution = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(render.resolution > 0.0)) return usage("--resolution needs a number > 0 (m per cell)");
    } else if (a == "--include-unfinished") {
      render.include_unfinished = true;
    } else if (a == "--painting" && i + 1 < argc) {
      const std::string p = argv[++i];
      if (p == "cartographer") {
        render.painting = ogm2pgbm::SubmapPainting::kCartographer;
        render.include_unfinished = true;  // cartographer_pbstream_to_ros_map paints them all
        render.interpolate = true;         // and resamples through cairo's filter
      } else if (p != "ours") {
        return usage("--painting must be ours or cartographer, got '" + p + "'");
      }
    } else if (a == "--compare" && i + 1 < argc) {
      compare = argv[++i];
    } else if (a == "-h" || a == "--help") {
      usage("renders the submaps of a Cartographer .pbstream into a map_server map");
      return 0;
    } else if (!a.empty() && a[0] != '-' && in.empty()) {
      in = a;
    } else {
      return usage("unexpected argument '" + a + "'");
    }
  }
  if (in.empty()) return usage("no input .pbstream given");
  if (stem.empty()) return usage("no --out STEM given");

  ogm2pgbm::PoseGraphMap map;
  ogm2pgbm::PbstreamReadInfo info;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    map = ogm2pgbm::readPbstream(in, {}, &info);
  } catch (const ogm2pgbm::PbstreamError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  const double read_s = secondsSince(t0);

  size_t finished = 0, points = 0;
  for (const auto& s : map.submaps) finished += s.finished;
  for (const auto& n : map.nodes) points += n.points.size();
  std::cout << in << ": format version " << map.format_version << ", " << map.num_trajectories << " trajectories, "
            << map.submaps.size() << " submaps (" << finished << " finished), " << map.nodes.size() << " nodes ("
            << points << " points), " << map.constraints.size() << " constraints, " << map.num_skipped_records
            << " skipped records; read in " << read_s << " s\n";

  const ogm2pgbm::ValidationReport report = ogm2pgbm::validate(map, &info);
  std::cout << report.toString();
  if (!report.ok()) {
    std::cerr << "error: pbstream '" << in << "' fails validation (" << report.errors.size()
              << " errors, listed above); no map written\n";
    return 2;
  }

  bim_map_server::OccupancyMap reference;
  if (!compare.empty()) {
    try {
      reference = bim_map_server::loadMap(compare);
    } catch (const bim_map_server::MapLoadError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 2;
    }
  }
  try {
    if (!compare.empty()) {
      // At the map's own cells, or painted at --resolution (bilinear, as cairo) and read under each map cell.
      ogm2pgbm::SubmapRenderOptions check_options;
      check_options.include_unfinished = true;
      check_options.resolution = render.resolution;
      check_options.interpolate = render.resolution > 0.0;
      const ogm2pgbm::CartographerRenderCheck c = ogm2pgbm::checkCartographerRendering(map, reference, check_options);
      std::printf("cartographer rendering vs %s: %.1f %% of %zu visible wall faces occupied (p >= 0.65), %.1f %% of "
                  "%zu free cells inside the building free (p <= 0.196)\n",
                  compare.c_str(), 100.0 * c.wallFacesOccupied(), c.wall_faces, 100.0 * c.freeCellsFree(), c.free_cells);
    }
    const auto t1 = std::chrono::steady_clock::now();
    const bim_map_server::OccupancyMap ogm = ogm2pgbm::renderSubmaps(map, render);
    const double render_s = secondsSince(t1);
    bim_map_server::saveMap(ogm, stem);
    // As saveMap classifies (the painter's output is graded).
    size_t occupied = 0, free = 0;
    for (int8_t v : ogm.data) {
      occupied += v >= 65;
      free += v >= 0 && v <= 19;
    }
    std::cout << "wrote " << stem << ".pgm/.yaml: " << ogm.width << " x " << ogm.height << " cells at "
              << ogm.resolution << " m, origin [" << ogm.origin_x << ", " << ogm.origin_y << ", " << ogm.origin_yaw
              << "], " << occupied << " occupied, " << free << " free, " << ogm.data.size() - occupied - free
              << " unknown; rendered in " << render_s << " s\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: pbstream '" << in << "': cannot render: " << e.what() << "\n";
    return 2;
  } catch (const bim_map_server::MapLoadError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
