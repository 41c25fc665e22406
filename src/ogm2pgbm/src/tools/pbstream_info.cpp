// pbstream_info: prints what a Cartographer .pbstream holds and whether it is a loadable frozen 2D map.
//
//   rosrun ogm2pgbm pbstream_info IN.pbstream
//
// Exit codes: 0 valid, 1 validation errors, 2 bad arguments or unreadable file.
#include <cstdio>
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

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help") {
    std::cerr << "usage: pbstream_info IN.pbstream\n";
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
  return report.ok() ? 0 : 1;
}
