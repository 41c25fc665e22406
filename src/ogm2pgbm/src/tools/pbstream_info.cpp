// pbstream_info: prints what a Cartographer .pbstream holds and whether it is a loadable frozen 2D map.
//
//   rosrun ogm2pgbm pbstream_info IN.pbstream [--start-trajectory X Y YAW]
//
// --start-trajectory prints the cartographer_ros start_trajectory call that starts a localization trajectory at
// the map-frame pose (X, Y, YAW): its initial pose is relative to trajectory 0's node at ros::Time(0), the first.
//
// Exit codes: 0 valid, 1 validation errors, 2 bad arguments or unreadable file.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"

namespace {

std::string pose(const ogm2pgbm::Rigid3& t) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(3) << "x " << t.translation.x() << " y " << t.translation.y() << " z "
      << t.translation.z() << " yaw " << t.yaw() << " rad";
  return out.str();
}

bool number(const char* text, double* out) {
  char* end = nullptr;
  *out = std::strtod(text, &end);
  return end && *end == '\0' && std::isfinite(*out);
}

}  // namespace

int main(int argc, char** argv) {
  const bool start = argc == 6 && std::string(argv[2]) == "--start-trajectory";
  double sx = 0.0, sy = 0.0, syaw = 0.0;
  if ((argc != 2 && !start) || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help" ||
      (start && !(number(argv[3], &sx) && number(argv[4], &sy) && number(argv[5], &syaw)))) {
    std::cerr << "usage: pbstream_info IN.pbstream [--start-trajectory X Y YAW]\n";
    return 2;
  }
  const std::string in = argv[1];
  ogm2pgbm::PoseGraphMap map;
  ogm2pgbm::PbstreamReadInfo info;
  try {
    map = ogm2pgbm::readPbstream(in, {}, &info);
  } catch (const ogm2pgbm::PbstreamError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }

  size_t intra = 0, points = 0;
  for (const auto& c : map.constraints) intra += c.tag == ogm2pgbm::Constraint::Tag::kIntraSubmap;
  for (const auto& n : map.nodes) points += n.points.size();
  std::cout << in << " (" << info.file_size << " bytes, " << info.num_records << " records)\n"
            << "  format version      " << map.format_version << "\n"
            << "  trajectories        " << map.num_trajectories << " (" << info.num_builder_options
            << " builder options entries)\n";
  for (size_t t = 0; t < info.trajectory_sensors.size(); ++t)
    std::cout << "  trajectory " << t << " sensors: "
              << (info.trajectory_sensors[t].empty() ? "(none)" : info.trajectory_sensors[t]) << "\n";
  for (size_t t = 0; t < map.builder_options.size(); ++t) {
    const ogm2pgbm::TrajectoryBuilderRecord& b = map.builder_options[t];
    if (!b.has_2d_options) {
      std::cout << "  trajectory " << t << " builder options: none recorded (empty options message)\n";
      continue;
    }
    std::cout << std::setprecision(6) << "  trajectory " << t << " builder options (2D): submaps " << b.num_range_data
              << " range data at " << b.resolution << " m, insertion hit " << b.hit_probability << " miss "
              << b.miss_probability << ", motion filter " << b.motion_filter_max_distance_meters << " m / "
              << b.motion_filter_max_angle_radians * 180.0 / M_PI << " deg / " << b.motion_filter_max_time_seconds
              << " s, range " << b.min_range << "-" << b.max_range << " m\n";
  }
  std::cout << "  submaps             " << map.submaps.size() << "\n"
            << "  nodes               " << map.nodes.size() << " (" << points << " points)\n"
            << "  constraints         " << map.constraints.size() << " (" << intra << " intra-submap, "
            << map.constraints.size() - intra << " inter-submap)\n"
            << "  skipped records     " << map.num_skipped_records << " (trajectory data " << info.num_trajectory_data
            << ", imu " << info.num_imu_data << ", odometry " << info.num_odometry_data << ", fixed frame "
            << info.num_fixed_frame_pose_data << ", landmark " << info.num_landmark_data << ", unknown "
            << info.num_unknown_records << ")\n";
  if (!map.nodes.empty()) {
    const auto& n = map.nodes.front();
    std::cout << std::fixed << std::setprecision(6) << "  first node (" << n.id.trajectory_id << ", " << n.id.node_index
              << "): time " << ogm2pgbm::fromUniversalTicks(n.timestamp) << " s (Unix), " << n.points.size() << " points\n"
              << "    global " << pose(n.global_pose) << "\n    local  " << pose(n.local_pose) << "\n";
    std::cout.unsetf(std::ios::fixed);
  }
  std::cout << "  submap list:\n";
  for (const auto& s : map.submaps) {
    const auto& g = s.grid;
    std::cout << "    (" << s.id.trajectory_id << ", " << s.id.submap_index << ") " << g.resolution << " m, "
              << g.num_x_cells << " x " << g.num_y_cells << " cells, " << s.num_range_data << " range data, "
              << (s.finished ? "finished" : "UNFINISHED") << ", global " << pose(s.global_pose) << "\n";
  }
  const ogm2pgbm::ValidationReport report = ogm2pgbm::validate(map, &info);
  std::cout << "validation:\n" << report.toString();
  if (start && !map.nodes.empty()) {
    // Cartographer takes the initial pose relative to trajectory 0's pose at the call's ros::Time(0): the
    // first node whose stamp is not earlier (ours: node 0 at the epoch; a real run's: its first node).
    const ogm2pgbm::Rigid3 relative = map.nodes.front().global_pose.inverse() * ogm2pgbm::Rigid3::from2D(sx, sy, syaw);
    Eigen::Quaterniond q = relative.rotation.normalized();
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // the same rotation, written with w >= 0
    std::cout << std::setprecision(9) << "start a localization trajectory at map pose (" << sx << ", " << sy << ", "
              << syaw << " rad):\n  rosservice call /start_trajectory \"{configuration_directory: 'CONFIG_DIR', "
              << "configuration_basename: 'CONFIG.lua', use_initial_pose: true, initial_pose: {position: {x: "
              << relative.translation.x() << ", y: " << relative.translation.y() << ", z: 0.0}, orientation: {x: "
              << q.x() << ", y: " << q.y() << ", z: " << q.z() << ", w: " << q.w()
              << "}}, relative_to_trajectory_id: 0}\"\n";
  }
  return report.ok() ? 0 : 1;
}
