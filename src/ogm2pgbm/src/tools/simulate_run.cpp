// simulate_run --world WORLD.yaml --trajectory TRAJ.csv --out RUN.bag: a simulated robot run as a ROS 1 bag.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bim_map_server/map_io.h"
#include "ogm2pgbm/bag_writer.h"
#include "ogm2pgbm/pose_graph_map.h"
#include "ogm2pgbm/run_simulator.h"

namespace fs = std::filesystem;
using namespace ogm2pgbm;

namespace {

const char* kUsage = R"(usage: simulate_run (--world WORLD.yaml | --world-mesh WORLD.ply) --trajectory TRAJ.csv --out RUN.bag [options]

Drives a simulated robot along a planned trajectory through an as-built world and writes what its sensors
see as a ROS 1 bag: /scan (sensor_msgs/LaserScan, frame laser), /odom (nav_msgs/Odometry, starting at zero)
and /tf (odom -> base_link), /tf_static (base_link -> laser) and /ground_truth (geometry_msgs/PoseStamped,
frame map). The world is a map_server map (2D, ray-cast through the grid) or a triangle mesh (3D, ray-cast
with Embree at the laser's height). The LiDAR is a Hokuyo UST-10LX as urg_node reports it (270 deg, 1081
beams, 40 Hz, 0.02-30 m in the message, rated to 10 m; Gaussian range noise, mixed pixels at depth edges,
glass mostly transparent, dropouts at grazing incidence, no return as an error code below range_min, the
mirror's sweep in time_increment); --sensor ideal gives an instantaneous ideal range finder (0.06-10 m,
Gaussian noise only, +Inf = no return). Odometry runs at 50 Hz with drift from Thrun's odometry motion model.
Prints a JSON summary on stdout.

inputs:
  --world WORLD.yaml         the as-built world the laser sees (map_server yaml); with --world-mesh: the
                             drivable map the robot's poses are checked against (optional)
  --world-mesh WORLD.ply     a 3D world: binary PLY triangles with a per-face uchar 'surface' (0 opaque, 1 glass)
  --trajectory TRAJ.csv      header t,x,y,yaw then one pose per line [s, m, m, rad], times increasing
  --people PEOPLE.csv        header t,id,x,y,radius: walking people as discs (optional)
  --out RUN.bag              output bag (written through a temporary file)

options:
  --seed N                   seed of range noise, sensor effects and odometry drift (default 1)
  --noise-free               exact ranges and odometry, no sensor effects
  --sensor ust10lx|ideal     the sensor model's defaults (default ust10lx); the options below change them
  --range-noise M            range noise standard deviation [m] (default 0.02)
  --range-limits MIN,MAX     range_min, range_max of the messages [m] (ust10lx: 0.02,30; ideal: 0.06,10)
  --detection-range R,D      every return up to R m, fewer and fewer up to D m (ust10lx: 10,25; 0,0 = off)
  --mixed-pixels P           probability of a mixed pixel per depth edge (ust10lx 0.3, ideal 0)
  --glass-return N,O         probability that glass returns the beam head-on, obliquely (ust10lx 0.8,0.05)
  --grazing-dropout DEG      dropouts rise from this incidence angle to 90 deg (ust10lx 75; 90 = off)
  --no-return inf|nan|code   how a beam without return reads (ust10lx: code = 0.001 m, below range_min)
  --sweep on|off             beams measured one after another over the scan (time_increment) or at once
  --laser-z M                laser height above base_link [m] (default 0.3; 3D worlds cast at floor + this)
  --floor-z M                the floor's z in the map frame [m] (default 0)
  --odom-alpha A1,A2,A3,A4   odometry motion model alphas (default 0.03,0.0006,0.02,0.002)
  --odom-step M,RAD          motion increment the alphas apply to (default 0.2,0.2)
  --scan-rate HZ             (default 40)       --odom-rate HZ   (default 50)
  --laser-x M, --laser-y M, --laser-yaw RAD     laser on base_link (default 0.2, 0, 0)
  --kidnap-at T              teleport the robot T s after the start ...
  --kidnap-skip S            ... to where the trajectory is S s later (default 20); odometry does not jump
  --start-time S             sim time of the trajectory's t = 0 [s] (default 1700000000)
  --threads N                ray-casting threads (default 1; results do not depend on it)
  -q, --quiet                no progress on stderr
  -h, --help                 this text
)";

[[noreturn]] void fail(const std::string& msg, int code = 2) {
  std::cerr << "simulate_run: " << msg << "\n";
  std::exit(code);
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

[[noreturn]] void usageError(const std::string& msg) {
  fail(msg + "\n(run simulate_run --help for usage)");
}

double number(const std::string& what, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || !end || *end != '\0' || !std::isfinite(v)) usageError(what + " expects a number, got '" + value + "'");
  return v;
}

std::vector<double> numbers(const std::string& what, const std::string& value, size_t n) {
  std::vector<double> out;
  std::stringstream ss(value);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(number(what, item));
  if (out.size() != n) usageError(what + " expects " + std::to_string(n) + " comma-separated numbers, got '" + value + "'");
  return out;
}

// A CSV file with a header naming its columns; every row parsed into the `wanted` columns' numbers.
std::vector<std::vector<double>> readCsv(const std::string& path, const std::vector<std::string>& wanted) {
  std::ifstream in(path);
  if (!in) fail(path + ": cannot open the file");
  std::string line;
  if (!std::getline(in, line)) fail(path + ": empty file, expected a header line '" + wanted.front() + ",...'");
  std::map<std::string, size_t> column;
  {
    std::stringstream ss(line);
    std::string name;
    for (size_t i = 0; std::getline(ss, name, ','); ++i) {
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      while (!name.empty() && name.front() == ' ') name.erase(0, 1);
      column[name] = i;
    }
  }
  std::vector<size_t> index;
  for (const std::string& w : wanted) {
    if (!column.count(w)) {
      std::string list;
      for (const auto& x : wanted) list += (list.empty() ? "" : ",") + x;
      fail(path + ": the header has no column '" + w + "' (expected the columns " + list + ")");
    }
    index.push_back(column[w]);
  }
  std::vector<std::vector<double>> rows;
  for (size_t lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    std::vector<double> row;
    for (size_t k = 0; k < index.size(); ++k) {
      if (index[k] >= cells.size())
        fail(path + ":" + std::to_string(lineno) + ": missing column '" + wanted[k] + "'");
      char* end = nullptr;
      const double v = std::strtod(cells[index[k]].c_str(), &end);
      while (end && (*end == ' ' || *end == '\r')) ++end;
      if (!end || *end != '\0' || !std::isfinite(v))
        fail(path + ":" + std::to_string(lineno) + ": column '" + wanted[k] + "' is not a number: '" + cells[index[k]] + "'");
      row.push_back(v);
    }
    rows.push_back(row);
  }
  if (rows.empty()) fail(path + ": no data rows after the header");
  return rows;
}

TimedTrajectory readTrajectory(const std::string& path) {
  std::vector<TimedPose> poses;
  for (const auto& r : readCsv(path, {"t", "x", "y", "yaw"})) poses.push_back({r[0], {r[1], r[2], r[3]}});
  try {
    return TimedTrajectory(std::move(poses));
  } catch (const std::invalid_argument& e) {
    fail(path + ": " + e.what());
  }
}

std::vector<PersonTrack> readPeople(const std::string& path) {
  std::map<int, PersonTrack> by_id;
  for (const auto& r : readCsv(path, {"t", "id", "x", "y", "radius"})) {
    PersonTrack& p = by_id[static_cast<int>(r[1])];
    p.id = static_cast<int>(r[1]);
    if (!p.t.empty() && !(r[0] > p.t.back()))
      fail(path + ": person " + std::to_string(p.id) + ": times must increase strictly");
    if (!(r[4] > 0.0)) fail(path + ": person " + std::to_string(p.id) + ": radius must be > 0");
    p.radius = r[4];
    p.t.push_back(r[0]);
    p.x.push_back(r[2]);
    p.y.push_back(r[3]);
  }
  std::vector<PersonTrack> out;
  for (auto& [id, p] : by_id) out.push_back(std::move(p));
  return out;
}

void writeBag(const std::string& path, const SimulatedRun& run, const RunSimulatorConfig& c, double t0) {
  BagFrames frames;
  frames.laser_x = c.laser_x;
  frames.laser_y = c.laser_y;
  frames.laser_yaw = c.laser_yaw;
  frames.laser_z = c.laser_z;
  const double scan_period = 1.0 / c.scan_rate, time_increment = beamTimeIncrement(c);
  SimulatedBagWriter bag(path, frames);
  bag.writeStaticTransforms(ros::Time(t0 + run.truth_times.front()));
  // Merge the three streams in time order; at equal stamps odometry (and tf) come first.
  size_t i = 0, j = 0, k = 0;
  while (i < run.odom_times.size() || j < run.truth_times.size() || k < run.scan_times.size()) {
    const double inf = 1e300;
    const double to = i < run.odom_times.size() ? run.odom_times[i] : inf;
    const double tg = j < run.truth_times.size() ? run.truth_times[j] : inf;
    const double ts = k < run.scan_times.size() ? run.scan_times[k] : inf;
    if (to <= tg && to <= ts) {
      bag.writeOdometry(ros::Time(t0 + to), run.odom[i], run.twist[i].v, run.twist[i].w);
      ++i;
    } else if (tg <= ts) {
      bag.writeGroundTruth(ros::Time(t0 + tg), run.truth[j]);
      ++j;
    } else {
      // The stamp is the first beam's time; time_increment 0 when the scan was cast at once.
      bag.writeScan(ros::Time(t0 + ts), c.laser, run.scans[k], scan_period, time_increment);
      ++k;
    }
  }
  bag.close();
}

}  // namespace

int main(int argc, char** argv) {
  std::string world_path, mesh_path, trajectory_path, people_path, out;
  // The sensor preset first (it sets the defaults the other options change), then everything else.
  std::string sensor = "ust10lx";
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--sensor") sensor = argv[i + 1];
  if (sensor != "ust10lx" && sensor != "ideal") usageError("--sensor expects ust10lx or ideal, got '" + sensor + "'");
  RunSimulatorConfig c = sensor == "ideal" ? RunSimulatorConfig{} : hokuyoUst10lxRun();
  double start_time = 1.7e9;
  bool quiet = false;
  bool kidnap_skip_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--world") world_path = value();
    else if (a == "--world-mesh") mesh_path = value();
    else if (a == "--sensor") value();  // read above
    else if (a == "--range-limits") {
      const auto v = numbers(a, value(), 2);
      if (!(v[0] >= 0.0 && v[1] > v[0])) usageError("--range-limits expects 0 <= MIN < MAX");
      c.laser.range_min = v[0];
      c.laser.range_max = v[1];
    } else if (a == "--detection-range") {
      const auto v = numbers(a, value(), 2);
      if (!(v[0] == 0.0 && v[1] == 0.0) && !(v[0] > 0.0 && v[1] > v[0]))
        usageError("--detection-range expects 0 < R < D (or 0,0 for no falloff)");
      c.lidar.rated_range = v[0];
      c.lidar.detection_range = v[1];
    } else if (a == "--mixed-pixels") c.lidar.mixed_pixel_probability = number(a, value());
    else if (a == "--glass-return") {
      const auto v = numbers(a, value(), 2);
      c.lidar.glass_return_normal = v[0];
      c.lidar.glass_return_oblique = v[1];
    } else if (a == "--grazing-dropout") c.lidar.grazing_dropout_start_deg = number(a, value());
    else if (a == "--no-return") {
      const std::string v = value();
      if (v == "inf") c.lidar.no_return = NoReturn::kInfinity;
      else if (v == "nan") c.lidar.no_return = NoReturn::kNaN;
      else if (v == "code") c.lidar.no_return = NoReturn::kBelowRangeMin;
      else usageError("--no-return expects inf, nan or code, got '" + v + "'");
    } else if (a == "--sweep") {
      const std::string v = value();
      if (v != "on" && v != "off") usageError("--sweep expects on or off, got '" + v + "'");
      c.lidar.sweep = v == "on";
    } else if (a == "--laser-z") c.laser_z = number(a, value());
    else if (a == "--floor-z") c.floor_z = number(a, value());
    else if (a == "--trajectory") trajectory_path = value();
    else if (a == "--people") people_path = value();
    else if (a == "--out" || a == "-o") out = value();
    else if (a == "--seed") {
      const double s = number(a, value());
      if (s < 0 || s != std::floor(s)) usageError("--seed expects a non-negative integer");
      c.seed = static_cast<uint64_t>(s);
    } else if (a == "--noise-free") c.noise_free = true;
    else if (a == "--range-noise") c.range_noise = number(a, value());
    else if (a == "--odom-alpha") {
      const auto v = numbers(a, value(), 4);
      c.odometry.alpha1 = v[0];
      c.odometry.alpha2 = v[1];
      c.odometry.alpha3 = v[2];
      c.odometry.alpha4 = v[3];
    } else if (a == "--odom-step") {
      const auto v = numbers(a, value(), 2);
      c.noise_step_distance = v[0];
      c.noise_step_angle = v[1];
    } else if (a == "--scan-rate") c.scan_rate = number(a, value());
    else if (a == "--odom-rate") c.odom_rate = number(a, value());
    else if (a == "--laser-x") c.laser_x = number(a, value());
    else if (a == "--laser-y") c.laser_y = number(a, value());
    else if (a == "--laser-yaw") c.laser_yaw = number(a, value());
    else if (a == "--kidnap-at") c.kidnap.at = number(a, value());
    else if (a == "--kidnap-skip") {
      c.kidnap.skip = number(a, value());
      kidnap_skip_given = true;
    } else if (a == "--start-time") start_time = number(a, value());
    else if (a == "--threads") c.threads = static_cast<int>(number(a, value()));
    else if (a == "-q" || a == "--quiet") quiet = true;
    else usageError("unknown argument '" + a + "'");
  }
  if (world_path.empty() && mesh_path.empty()) usageError("no world given (--world WORLD.yaml or --world-mesh WORLD.ply)");
  for (double p : {c.lidar.mixed_pixel_probability, c.lidar.glass_return_normal, c.lidar.glass_return_oblique})
    if (!(p >= 0.0 && p <= 1.0)) usageError("--mixed-pixels and --glass-return expect probabilities in [0, 1]");
  if (!(c.lidar.grazing_dropout_start_deg >= 0.0)) usageError("--grazing-dropout expects an angle >= 0 deg");
  if (trajectory_path.empty()) usageError("no trajectory given (--trajectory TRAJ.csv)");
  if (out.empty()) usageError("no output given (--out RUN.bag)");
  if (c.odometry.alpha1 < 0 || c.odometry.alpha2 < 0 || c.odometry.alpha3 < 0 || c.odometry.alpha4 < 0)
    usageError("--odom-alpha values must be >= 0");
  if (c.kidnap.enabled() && !kidnap_skip_given) c.kidnap.skip = 20.0;
  if (kidnap_skip_given && !c.kidnap.enabled()) usageError("--kidnap-skip needs --kidnap-at");
  if (start_time <= 0.0) usageError("--start-time must be > 0");

  const auto wall_start = std::chrono::steady_clock::now();
  bim_map_server::OccupancyMap world;
  if (!world_path.empty()) {
    try {
      world = bim_map_server::loadMap(world_path);
    } catch (const bim_map_server::MapLoadError& e) {
      fail(e.what());
    }
  }
  std::unique_ptr<MeshWorld> mesh;
  if (!mesh_path.empty()) {
    try {
      mesh = std::make_unique<MeshWorld>(MeshWorld::loadPly(mesh_path));
    } catch (const MeshLoadError& e) {
      fail(e.what());
    }
    if (mesh->triangleCount() == 0) fail(mesh_path + ": the mesh has no triangles");
    const double z = c.floor_z + c.laser_z;
    if (z < mesh->zMin() || z > mesh->zMax())
      fail(mesh_path + ": the laser's plane z = " + std::to_string(z) + " m misses the mesh (z " +
           std::to_string(mesh->zMin()) + " .. " + std::to_string(mesh->zMax()) + " m): check --floor-z / --laser-z");
  }
  const std::string world_name = mesh ? mesh_path : world_path;
  const TimedTrajectory trajectory = readTrajectory(trajectory_path);
  const std::vector<PersonTrack> people = people_path.empty() ? std::vector<PersonTrack>{} : readPeople(people_path);
  if (!quiet) {
    if (mesh)
      std::cerr << "[simulate_run] " << mesh_path << ": " << mesh->triangleCount() << " triangles ("
                << mesh->count(Surface::kGlass) << " glass), laser plane at z = " << c.floor_z + c.laser_z << " m";
    else
      std::cerr << "[simulate_run] " << world_path << ": " << world.width << " x " << world.height << " cells at "
                << world.resolution << " m";
    std::cerr << "; " << trajectory.samples().size() << " trajectory poses over "
              << trajectory.endTime() - trajectory.startTime() << " s; " << people.size() << " people; sensor "
              << sensor << "\n";
  }

  SimulatedRun run;
  const auto sim_start = std::chrono::steady_clock::now();
  const auto simulator = [&]() {
    return mesh ? RunSimulator(*mesh, c, world_path.empty() ? nullptr : &world) : RunSimulator(world, c);
  };
  try {
    run = simulator().simulate(trajectory, people);
  } catch (const std::invalid_argument& e) {
    fail(trajectory_path + " in " + world_name + ": " + e.what());
  }
  const double sim_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - sim_start).count();
  try {
    writeBag(out, run, c, start_time);
  } catch (const std::exception& e) {
    fail(e.what());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double duration = run.odom_times.back() - run.odom_times.front();
  // The drift at the end: odometry anchored at the first true pose vs. the truth (meaningless after a kidnap).
  const Rigid3 anchor = Rigid3::from2D(run.truth.front().x, run.truth.front().y, run.truth.front().yaw);
  const Pose2D& o = run.odom.back();
  const Rigid3 dead_reckoning = anchor * Rigid3::from2D(o.x, o.y, o.yaw);
  const Pose2D truth_end = simulator().truthAt(trajectory, run.odom_times.back());
  const double drift = std::hypot(dead_reckoning.translation.x() - truth_end.x,
                                  dead_reckoning.translation.y() - truth_end.y);
  std::printf(
      "{\"bag\": %s, \"bag_bytes\": %ju, \"duration_s\": %.3f, \"scans\": %zu, \"odometry\": %zu, "
      "\"ground_truth\": %zu, \"people\": %zu, \"path_length_m\": %.3f, \"odom_end_error_m\": %.4f, "
      "\"simulation_wall_s\": %.3f, \"wall_s\": %.3f, \"speed\": %.2f, \"seed\": %ju, \"noise_free\": %s, "
      "\"kidnap_at\": %.3f, \"kidnap_skip\": %.3f, \"world_model\": \"%s\", \"sensor\": \"%s\", "
      "\"time_increment\": %.9g, \"range_min\": %g, \"range_max\": %g, \"triangles\": %zu, \"glass_triangles\": %zu}\n",
      jsonString(out).c_str(), static_cast<uintmax_t>(fs::file_size(out)), duration, run.scan_times.size(), run.odom_times.size(),
      run.truth_times.size(), people.size(), run.path_length, drift, sim_seconds, wall, duration / wall,
      static_cast<uintmax_t>(c.seed), c.noise_free ? "true" : "false", c.kidnap.at, c.kidnap.skip,
      mesh ? "mesh" : "raster", sensor.c_str(), beamTimeIncrement(c), c.laser.range_min, c.laser.range_max,
      mesh ? mesh->triangleCount() : size_t{0}, mesh ? mesh->count(Surface::kGlass) : size_t{0});
  if (!quiet)
    std::cerr << "[simulate_run] wrote " << out << ": " << duration << " s simulated in " << wall << " s ("
              << duration / wall << "x real time)\n";
  return 0;
}
