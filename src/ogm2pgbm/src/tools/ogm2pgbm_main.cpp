// ogm2pgbm MAP.yaml -o MAP.pbstream [options]: occupancy grid -> Cartographer pose-graph map, written directly.
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/bag_writer.h"
#include "ogm2pgbm/motion.h"
#include "ogm2pgbm/pbstream_writer.h"
#include "ogm2pgbm/pipeline.h"
#include "ogm2pgbm/preview.h"

namespace fs = std::filesystem;
using namespace ogm2pgbm;

namespace {

const char* kUsage = R"(usage: ogm2pgbm MAP.yaml -o MAP.pbstream [options]

Builds a Cartographer-compatible pose-graph map (.pbstream) from a map_server occupancy grid: free space
inside the building -> skeleton -> wavefront coverage path -> ray-cast scans at known poses -> submaps.
No SLAM is run: every pose is known, so the map is written directly. The pbstream's global frame is the
OGM's world frame.

options:
  -o, --output FILE          output .pbstream (required)
  --resolution M             submap resolution [m] (default: the map's own, at least 0.025)
  --beams N                  virtual LiDAR beams per scan (default 720)
  --fov DEG                  field of view [deg] (default 360)
  --range-max M              maximum range [m] (default 15)
  --range-min M              minimum range [m] (default 0.06)
  --spacing M                distance between scans along the path [m] (default 0.2, Cartographer's
                             motion filter distance)
  --scans-per-submap N       num_range_data: a new submap every N scans, each holding up to 2N (default 90)
  --grid-model MODEL         known (default): every cell a submap's scans touch is set from the map, walls
                             at p 0.9 and free space at p 0.1 (Cartographer's limits), unknown beyond;
                             insertion: Cartographer's hit/miss odds updates (hit 0.55, miss 0.49), a
                             SLAM-like map whose walls and little-seen free space stay grey
  --node-stamps STAMPS       epoch (default): node k at the Unix epoch + k x 100 ns, earlier than any live
                             ROS time, so a Cartographer localization trajectory never looks stale against
                             the map; path: the virtual robot's times from --start-time (given --start-time
                             alone, path)
  --planning-resolution M    grid of the skeleton / coverage planner [m] (default 0.1)
  --max-gap M                for maps that are white outside: openings up to M are closed (default 1.5)
  --speed M_S                virtual robot speed for timestamps [m/s] (default 0.5)
  --start-time S             Unix time of the first scan in the --bag (default 1700000000)
  --bag FILE                 also write the simulated run as a ROS 1 bag (/scan /odom /tf /tf_static
                             /ground_truth, sim-time stamps) to run real Cartographer offline
  --preview FILE             PNG preview (default: OUTPUT with .posegraph.png); --no-preview to skip
  --threads N                worker threads (default: all cores)
  -q, --quiet                no progress output
  -h, --help                 this text
)";

[[noreturn]] void usageError(const std::string& msg) {
  std::cerr << "ogm2pgbm: " << msg << "\n(run ogm2pgbm --help for usage)\n";
  std::exit(2);
}

double number(const std::string& opt, const char* value) {
  char* end = nullptr;
  const double v = std::strtod(value, &end);
  if (!end || *end != '\0' || !std::isfinite(v)) usageError(opt + " expects a number, got '" + value + "'");
  return v;
}

double peakMemoryMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// Every pose of the trajectory gets a scan in the bag (nodes reuse theirs), so real Cartographer sees the
// virtual robot's whole drive.
void writeBag(const std::string& path, const Ogm2PgbmResult& r, const LaserSpec& spec, const RayCaster& caster) {
  SimulatedBagWriter bag(path, BagFrames{});
  const std::vector<Pose2D> odom = simulateOdometry(r.poses, OdometryNoise{});  // exact: poses are known
  bag.writeStaticTransforms(ros::Time(r.times.front()));
  size_t node = 0;
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const ros::Time t(r.times[i]);
    double v = 0.0, w = 0.0;
    if (i + 1 < r.poses.size()) {
      const double dt = r.times[i + 1] - r.times[i];
      v = std::hypot(r.poses[i + 1].x - r.poses[i].x, r.poses[i + 1].y - r.poses[i].y) / dt;
      w = std::remainder(r.poses[i + 1].yaw - r.poses[i].yaw, 2 * M_PI) / dt;
    }
    bag.writeOdometry(t, odom[i], v, w);
    bag.writeGroundTruth(t, r.poses[i]);
    while (node < r.node_poses.size() && r.node_poses[node] < i) ++node;
    const bool is_node = node < r.node_poses.size() && r.node_poses[node] == i;
    const std::vector<RayResult> rays = is_node ? r.scans[node] : caster.scan(r.poses[i].x, r.poses[i].y, r.poses[i].yaw, spec);
    bag.writeScan(t, spec, toLaserRanges(rays, spec), 0.0, 0.0);
  }
  bag.close();
}

}  // namespace

int main(int argc, char** argv) {
  std::string input, output, bag, preview;
  bool want_preview = true, quiet = false;
  Ogm2PgbmOptions o;
  o.start_time = 1.7e9;
  std::string node_stamps;  // "" = epoch, or path when --start-time is given
  int beams = 720;
  double fov_deg = 360.0, range_max = 15.0, range_min = 0.06;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "-o" || a == "--output") output = value();
    else if (a == "--resolution") {
      o.submaps.resolution = number(a, value());
        }
    else if (a == "--beams") beams = static_cast<int>(number(a, value()));
    else if (a == "--fov") fov_deg = number(a, value());
    else if (a == "--range-max") range_max = number(a, value());
    else if (a == "--range-min") range_min = number(a, value());
    else if (a == "--spacing") o.waypoints.spacing = number(a, value());
    else if (a == "--scans-per-submap") o.submaps.num_range_data = static_cast<int>(number(a, value()));
    else if (a == "--planning-resolution") o.planning_resolution = number(a, value());
    else if (a == "--max-gap") o.free_space.max_gap = number(a, value());
    else if (a == "--speed") o.speed = number(a, value());
    else if (a == "--start-time") {
      o.start_time = number(a, value());
      if (node_stamps.empty()) node_stamps = "path (--start-time)";
    } else if (a == "--node-stamps") {
      node_stamps = value();
      if (node_stamps != "epoch" && node_stamps != "path") usageError("--node-stamps must be epoch or path");
    } else if (a == "--grid-model") {
      const std::string m = value();
      if (m == "known") o.submaps.grid_model = GridModel::kKnown;
      else if (m == "insertion") o.submaps.grid_model = GridModel::kInsertion;
      else usageError("--grid-model must be known or insertion, got '" + m + "'");
    }
    else if (a == "--bag") bag = value();
    else if (a == "--preview") preview = value();
    else if (a == "--no-preview") want_preview = false;
    else if (a == "--threads") o.threads = static_cast<int>(number(a, value()));
    else if (a == "-q" || a == "--quiet") quiet = true;
    else if (!a.empty() && a[0] == '-') usageError("unknown option " + a);
    else if (input.empty()) input = a;
    else usageError("more than one input map given ('" + input + "', '" + a + "')");
  }
  if (input.empty()) usageError("no input map (a map_server .yaml) given");
  if (output.empty()) usageError("no output given (-o MAP.pbstream)");
  if (beams < 3 || beams > 100000) usageError("--beams must be within 3..100000");
  if (fov_deg <= 0.0 || fov_deg > 360.0) usageError("--fov must be within (0, 360]");
  if (range_max <= range_min || range_min < 0.0) usageError("--range-max must exceed --range-min >= 0");
  if (o.waypoints.spacing <= 0.0) usageError("--spacing must be > 0");
  if (o.submaps.num_range_data < 1) usageError("--scans-per-submap must be >= 1");
  if (o.planning_resolution <= 0.0) usageError("--planning-resolution must be > 0");
  if (o.speed <= 0.0) usageError("--speed must be > 0");
  o.sensor = LaserSpec::fromFieldOfView(beams, fov_deg * M_PI / 180.0, range_min, range_max);
  o.node_timestamps = node_stamps.rfind("path", 0) == 0 ? NodeTimestamps::kAlongPath : NodeTimestamps::kUnixEpoch;
  // Not STEM.png: ifc2ogm's map preview of the same stem sits there.
  if (want_preview && preview.empty()) preview = fs::path(output).replace_extension(".posegraph.png").string();

  const auto start = std::chrono::steady_clock::now();
  bim_map_server::OccupancyMap map;
  try {
    map = bim_map_server::loadMap(input);
  } catch (const bim_map_server::MapLoadError& e) {
    std::cerr << "ogm2pgbm: " << e.what() << "\n";
    return 2;
  }
  const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!quiet)
    std::cerr << "[ogm2pgbm] " << input << ": " << map.width << " x " << map.height << " cells at " << map.resolution
              << " m\n";

  std::string last_stage;
  Ogm2PgbmPipeline pipeline(o, [&](const std::string& stage, double f) {
    if (quiet) return;
    if (stage != last_stage) {
      std::cerr << "[ogm2pgbm] " << stage << "...\n";
      last_stage = stage;
    } else if (f > 0.0 && f < 1.0) {
      std::cerr << "[ogm2pgbm]   " << stage << " " << static_cast<int>(f * 100) << " %\n";
    }
  });
  Ogm2PgbmResult result;
  try {
    result = pipeline.run(map);
  } catch (const std::exception& e) {
    std::cerr << "ogm2pgbm: map '" << input << "': " << e.what() << "\n";
    return 2;
  }
  if (!result.free_space.warning.empty()) std::cerr << "ogm2pgbm: warning: map '" << input << "': " << result.free_space.warning << "\n";

  const auto write_start = std::chrono::steady_clock::now();
  // All or nothing, and an earlier map stays until this run has all its files: the bag goes to a temporary name,
  // the preview and then the pbstream each through their own temporary file, the bag is renamed last.
  const std::string bag_tmp = bag + ".tmp" + std::to_string(::getpid()) + ".bag";
  bool preview_written = false;
  try {
    if (!bag.empty()) writeBag(bag_tmp, result, o.sensor, RayCaster(map, o.free_space.free_max, o.free_space.occupied_min));
    if (want_preview) writePng(renderPreview(map, result), preview);
    preview_written = want_preview;
    writePbstream(result.map, output);
    if (!bag.empty()) fs::rename(bag_tmp, bag);
  } catch (const std::exception& e) {
    std::error_code ec;
    if (!bag.empty()) fs::remove(bag_tmp, ec);
    if (preview_written) fs::remove(preview, ec);
    std::cerr << "ogm2pgbm: " << e.what() << "\n";
    return 2;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();

  const PoseGraphMap& m = result.map;
  const TrajectoryNode& first = m.nodes.front();
  std::printf("ogm2pgbm: wrote %s (%.1f MB): %zu submaps, %zu nodes, %zu constraints, %zu free-space part(s), "
              "path %.1f m, in %.2f s, peak memory %.0f MiB\n",
              output.c_str(), fs::file_size(output) / 1e6, m.submaps.size(), m.nodes.size(), m.constraints.size(),
              result.segment_starts.size(), result.path_length, seconds, peakMemoryMiB());
  if (!quiet) {
    std::string stages = " load " + std::to_string(load_seconds).substr(0, 5) + " s;";
    for (const auto& [name, s] : result.stage_seconds) stages += " " + name + " " + std::to_string(s).substr(0, 5) + " s;";
    std::printf("ogm2pgbm: stages:%s write %.3f s\n", stages.c_str(), write_seconds);
  }
  std::printf("ogm2pgbm: the global frame is the map's frame. First node (trajectory 0, node 0) at x=%.3f y=%.3f "
              "yaw=%.4f rad: cartographer_ros start_trajectory initial poses relative to trajectory 0 are relative "
              "to this node, not to the map origin.\n",
              first.global_pose.translation.x(), first.global_pose.translation.y(), first.global_pose.yaw());
  std::printf("ogm2pgbm: grids: %s; node stamps: %s\n",
              o.submaps.grid_model == GridModel::kKnown ? "known cells set from the map (walls p 0.9, free p 0.1)"
                                                        : "simulated insertion (hit 0.55, miss 0.49)",
              o.node_timestamps == NodeTimestamps::kUnixEpoch
                  ? "the Unix epoch + 100 ns per node (earlier than any live ROS time)"
                  : "along the virtual robot's path");
  if (want_preview) std::printf("ogm2pgbm: preview %s\n", preview.c_str());
  if (!bag.empty()) std::printf("ogm2pgbm: bag %s\n", bag.c_str());
  return 0;
}
