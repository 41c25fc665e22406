// Writes a simulated robot run as a bag for the rostests (until the scenario bench lands): a coverage
// path through MAP, ray-cast UST-10LX scans in the same map (scenario 1) or in a furnished copy the map
// does not know (scenario 2), drifting odometry and an optional kidnapping. Topics as ogm2pgbm's
// SimulatedBagWriter writes them: /scan /odom /tf /tf_static /ground_truth.
//
//   make_scenario_bag MAP.yaml OUT.bag [--furniture N] [--duration S] [--start I] [--kidnap-time S] [--seed N]
#include <cstdio>
#include <string>

#include "bim_map_server/map_io.h"
#include "gmcl_handoff/simulation.h"
#include "ogm2pgbm/bag_writer.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: make_scenario_bag MAP.yaml OUT.bag [--furniture N] [--duration S] [--start I] "
                         "[--kidnap-time S] [--seed N]\n");
    return 2;
  }
  namespace sim = gmcl_handoff::sim;
  sim::SimulationOptions o;
  int furniture = 0;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--furniture") furniture = std::stoi(v);
    else if (a == "--duration") o.duration = std::stod(v);
    else if (a == "--start") o.start_index = std::stoul(v);
    else if (a == "--kidnap-time") o.kidnap_time = std::stod(v);
    else if (a == "--seed") o.seed = o.odometry.seed = std::stoull(v);
    else {
      std::fprintf(stderr, "make_scenario_bag: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  try {
    const auto map = bim_map_server::loadMap(argv[1]);
    const auto path = sim::coveragePath(map, 0.1);
    const auto world = furniture > 0 ? sim::addFurniture(map, furniture, path, 0.6, o.seed) : map;
    const sim::Run run = sim::simulate(world, path, o);
    ogm2pgbm::BagFrames frames;
    frames.laser_x = o.laser_mount.x;
    frames.laser_y = o.laser_mount.y;
    frames.laser_yaw = o.laser_mount.yaw;
    ogm2pgbm::SimulatedBagWriter bag(argv[2], frames);
    bag.writeStaticTransforms(ros::Time(run.steps.front().t));
    for (size_t k = 0; k < run.steps.size(); ++k) {
      const sim::Step& s = run.steps[k];
      const ros::Time t(s.t);
      const double dt = k ? s.t - run.steps[k - 1].t : 0.1;
      const double v = k ? std::hypot(s.odom.x - run.steps[k - 1].odom.x, s.odom.y - run.steps[k - 1].odom.y) / dt : 0.0;
      bag.writeOdometry(t, s.odom, v, 0.0);
      bag.writeGroundTruth(t, s.truth);
      bag.writeScan(t, run.laser, s.ranges, 0.025, 0.0);  // cast at once: no sweep
    }
    bag.close();
    std::printf("make_scenario_bag: %s: %zu scans, %.1f s, kidnapping at step %zu, %d boxes of furniture\n", argv[2],
                run.steps.size(), run.steps.back().t - run.steps.front().t,
                run.kidnap_step < run.steps.size() ? run.kidnap_step : 0, furniture);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_scenario_bag: %s\n", e.what());
    return 1;
  }
  return 0;
}
