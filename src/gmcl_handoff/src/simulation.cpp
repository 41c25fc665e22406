#include "gmcl_handoff/simulation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "ogm2pgbm/pipeline.h"

namespace gmcl_handoff::sim {

using bim_map_server::OccupancyMap;
using ogm2pgbm::Pose2D;

namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Pose2D compose(const Pose2D& a, const Pose2D& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap(a.yaw + b.yaw)};
}

Pose2D between(const Pose2D& a, const Pose2D& b) {  // a^-1 * b
  const double c = std::cos(a.yaw), s = std::sin(a.yaw), dx = b.x - a.x, dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy, wrap(b.yaw - a.yaw)};
}

}  // namespace

std::vector<Pose2D> coveragePath(const OccupancyMap& map, double spacing) {
  ogm2pgbm::Ogm2PgbmOptions o;
  o.waypoints.spacing = spacing;
  o.sensor = ogm2pgbm::LaserSpec::fromFieldOfView(8, 2.0 * M_PI, 0.06, 1.0);  // the path is all we need
  const ogm2pgbm::Ogm2PgbmResult r = ogm2pgbm::Ogm2PgbmPipeline(o).run(map);
  // The longest connected part of the path.
  size_t best_begin = 0, best_end = r.poses.size();
  size_t best_len = 0;
  for (size_t k = 0; k < r.segment_starts.size(); ++k) {
    const size_t b = r.segment_starts[k];
    const size_t e = k + 1 < r.segment_starts.size() ? r.segment_starts[k + 1] : r.poses.size();
    if (e - b > best_len) best_len = e - b, best_begin = b, best_end = e;
  }
  return std::vector<Pose2D>(r.poses.begin() + best_begin, r.poses.begin() + best_end);
}

Run simulate(const OccupancyMap& world, const std::vector<Pose2D>& path_in, const SimulationOptions& options) {
  if (path_in.size() < 2) throw std::invalid_argument("simulate: the path has fewer than two poses");
  // There and back again: at the end of the path the robot turns round instead of jumping to its start.
  std::vector<Pose2D> path = path_in;
  for (auto it = path_in.rbegin(); it != path_in.rend(); ++it) path.push_back({it->x, it->y, wrap(it->yaw + M_PI)});
  Run run;
  run.laser = options.laser;
  run.laser_mount = options.laser_mount;
  // True poses and the odometry the wheels would measure (a kidnapping is no wheel motion).
  std::vector<Pose2D> truth, wheels;
  std::vector<double> times;
  size_t i = options.start_index % path.size();
  double t = options.start_time;
  truth.push_back(path[i]);
  wheels.push_back(path[i]);
  times.push_back(t);
  bool kidnapped = options.kidnap_time < 0.0;
  while (t - options.start_time < options.duration) {
    size_t next = (i + 1) % path.size();
    double dt;
    if (!kidnapped && t - options.start_time >= options.kidnap_time) {
      // Carried away: the first pose further along the path at least kidnap_distance from here (or the
      // farthest one, in a small building).
      next = i;
      double farthest = 0.0;
      for (size_t k = 1; k < path.size(); ++k) {
        const size_t j = (i + k) % path.size();
        const double d = std::hypot(path[j].x - path[i].x, path[j].y - path[i].y);
        if (d > farthest) farthest = d, next = j;
        if (d >= options.kidnap_distance) break;
      }
      kidnapped = true;
      run.kidnap_step = truth.size();
      dt = 1.0;
      wheels.push_back(wheels.back());
    } else {
      const Pose2D& a = path[i];
      const Pose2D& b = path[next];
      const double d = std::hypot(b.x - a.x, b.y - a.y);
      dt = std::max({d / options.speed, std::abs(wrap(b.yaw - a.yaw)) / options.angular_speed, 1e-3});
      if (d > 1.0) dt = 1.0;  // a jump between path parts
      wheels.push_back(compose(wheels.back(), between(a, b)));
    }
    t += dt;
    i = next;
    truth.push_back(path[i]);
    times.push_back(t);
  }
  const std::vector<Pose2D> odom = ogm2pgbm::simulateOdometry(wheels, options.odometry);

  ogm2pgbm::RayCaster caster(world);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.range_noise);
  const auto& spec = options.laser;
  run.steps.resize(truth.size());
  for (size_t k = 0; k < truth.size(); ++k) {
    Step& s = run.steps[k];
    s.t = times[k];
    s.truth = truth[k];
    // Odometry starts at the origin of the odom frame, as a robot's does.
    s.odom = between(odom.front(), odom[k]);
    const Pose2D laser = compose(truth[k], options.laser_mount);
    const auto rays = caster.scan(laser.x, laser.y, laser.yaw, spec);
    s.ranges.resize(rays.size());
    for (size_t b = 0; b < rays.size(); ++b) {
      double r = rays[b].range + (options.range_noise > 0.0 ? noise(rng) : 0.0);
      s.ranges[b] = rays[b].hit() && r >= spec.range_min && r < spec.range_max
                        ? static_cast<float>(r)
                        : std::numeric_limits<float>::infinity();
    }
  }
  return run;
}

OccupancyMap addFurniture(const OccupancyMap& map, int count, const std::vector<Pose2D>& path, double keep_clear,
                          uint64_t seed) {
  OccupancyMap out = map;
  std::mt19937_64 rng(seed);
  std::vector<std::pair<int, int>> free;
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x)
      if (map.at(x, y) == bim_map_server::kFree) free.emplace_back(x, y);
  if (free.empty()) return out;
  std::uniform_real_distribution<double> size(0.3, 1.2);
  const double res = map.resolution;
  int placed = 0;
  for (int attempt = 0; attempt < 50 * count && placed < count; ++attempt) {
    const auto [cx, cy] = free[std::uniform_int_distribution<size_t>(0, free.size() - 1)(rng)];
    const double w = size(rng), h = size(rng);
    double wx, wy;
    map.cellCenter(cx, cy, &wx, &wy);
    // Keep the robot's path clear: no corner of the box within keep_clear of a path pose.
    bool blocks = false;
    for (const Pose2D& p : path) {
      const double dx = std::max(0.0, std::abs(p.x - wx) - w / 2), dy = std::max(0.0, std::abs(p.y - wy) - h / 2);
      if (std::hypot(dx, dy) < keep_clear) {
        blocks = true;
        break;
      }
    }
    if (blocks) continue;
    const int hw = static_cast<int>(w / (2 * res)), hh = static_cast<int>(h / (2 * res));
    for (int y = cy - hh; y <= cy + hh; ++y)
      for (int x = cx - hw; x <= cx + hw; ++x)
        if (out.inside(x, y) && out.at(x, y) == bim_map_server::kFree) out.at(x, y) = bim_map_server::kOccupied;
    ++placed;
  }
  return out;
}

RangeScan toRangeScan(const Run& run, const Step& step) {
  RangeScan s;
  s.stamp = step.t;
  s.angle_min = run.laser.angle_min;
  s.angle_increment = run.laser.angle_increment;
  s.range_min = run.laser.range_min;
  s.range_max = run.laser.range_max;
  s.ranges = step.ranges;
  s.laser_pose = {run.laser_mount.x, run.laser_mount.y, run.laser_mount.yaw};
  return s;
}

OccupancyMap syntheticOffice(int cells, double resolution, double room, uint64_t seed) {
  OccupancyMap m(cells, cells, resolution, 0.0, 0.0, bim_map_server::kFree);
  std::mt19937_64 rng(seed);
  const int wall = std::max(1, static_cast<int>(std::lround(0.15 / resolution)));
  const int pitch = std::max(4 * wall, static_cast<int>(std::lround(room / resolution)));
  const int door = std::max(2, static_cast<int>(std::lround(1.0 / resolution)));
  auto fill = [&](int x0, int y0, int x1, int y1, int8_t v) {
    for (int y = std::max(0, y0); y < std::min(cells, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(cells, x1); ++x) m.at(x, y) = v;
  };
  // Walls on a grid of rooms, each wall segment with one door at a random place.
  for (int k = 0; k * pitch <= cells; ++k) {
    fill(k * pitch, 0, k * pitch + wall, cells, bim_map_server::kOccupied);
    fill(0, k * pitch, cells, k * pitch + wall, bim_map_server::kOccupied);
  }
  std::uniform_int_distribution<int> along(wall + 1, std::max(wall + 1, pitch - door - 1));
  for (int a = 0; a * pitch < cells; ++a)
    for (int b = 1; b * pitch < cells - wall; ++b) {
      const int d1 = a * pitch + along(rng), d2 = a * pitch + along(rng);
      fill(b * pitch, d1, b * pitch + wall, d1 + door, bim_map_server::kFree);   // door in a vertical wall
      fill(d2, b * pitch, d2 + door, b * pitch + wall, bim_map_server::kFree);   // door in a horizontal wall
    }
  // A column or cupboard in some rooms, so rooms differ.
  std::bernoulli_distribution has_box(0.5);
  std::uniform_int_distribution<int> box(2 * wall, std::max(2 * wall, pitch / 3));
  for (int a = 0; a * pitch < cells; ++a)
    for (int b = 0; b * pitch < cells; ++b)
      if (has_box(rng)) {
        const int x = a * pitch + 2 * wall + along(rng) / 2, y = b * pitch + 2 * wall + along(rng) / 2;
        fill(x, y, x + box(rng), y + box(rng), bim_map_server::kOccupied);
      }
  // The outer wall closes the building.
  fill(0, 0, cells, wall, bim_map_server::kOccupied);
  fill(0, cells - wall, cells, cells, bim_map_server::kOccupied);
  fill(0, 0, wall, cells, bim_map_server::kOccupied);
  fill(cells - wall, 0, cells, cells, bim_map_server::kOccupied);
  return m;
}

MirrorFloor mirrorFloor(int offices, double res) {
  const double wall = 0.2, core = 3.0, office = 4.0, depth = 3.5, corridor = 1.0, door = 1.0;
  const double alcove_depth = 1.5, alcove_y0 = -0.9, alcove_y1 = 0.5;
  MirrorFloor f;
  f.corridor_half_width = corridor;
  f.wing_end = core + office * offices;
  const double half_y = corridor + wall + depth + wall;            // outer face of the long walls
  const double half_x = f.wing_end + alcove_depth + wall + 0.5;    // room for the alcove, same both sides
  const int nx = static_cast<int>(std::lround(2.0 * (half_x + 0.5) / res));
  const int ny = static_cast<int>(std::lround(2.0 * (half_y + 0.5) / res));
  OccupancyMap m(nx, ny, res, -nx * res / 2, -ny * res / 2, bim_map_server::kUnknown);
  auto fill = [&](double x0, double y0, double x1, double y1, int8_t v) {
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        double wx, wy;
        m.cellCenter(x, y, &wx, &wy);
        if (wx > x0 && wx < x1 && wy > y0 && wy < y1) m.at(x, y) = v;
      }
  };
  const double end = f.wing_end;
  // The building's shell (walls between everything), then its rooms carved out.
  fill(-end - wall, -half_y, end + wall, half_y, bim_map_server::kOccupied);
  fill(end, alcove_y0 - wall, end + alcove_depth + wall, alcove_y1 + wall, bim_map_server::kOccupied);
  fill(-end, -corridor, end, corridor, bim_map_server::kFree);                // the corridor
  fill(end - 0.01, alcove_y0, end + alcove_depth, alcove_y1, bim_map_server::kFree);  // the alcove (+x only)
  for (const double side : {1.0, -1.0}) {
    const double y0 = side > 0 ? corridor + wall : -corridor - wall - depth, y1 = y0 + depth;
    // The stair core: one room each side of the corridor, its door in the middle.
    fill(-core + wall / 2, y0, core - wall / 2, y1, bim_map_server::kFree);
    for (const double wing : {1.0, -1.0})
      for (int i = 0; i < offices; ++i) {
        const double a = core + office * i + wall / 2, b = core + office * (i + 1) - wall / 2;
        const double x0 = wing > 0 ? a : -b, x1 = wing > 0 ? b : -a;
        fill(x0, y0, x1, y1, bim_map_server::kFree);
        // The door onto the corridor, in the middle of the office's corridor wall.
        const double xc = 0.5 * (x0 + x1);
        fill(xc - door / 2, side > 0 ? corridor - 0.01 : -corridor - wall, xc + door / 2,
             side > 0 ? corridor + wall : -corridor + 0.01, bim_map_server::kFree);
      }
    fill(-door / 2, side > 0 ? corridor - 0.01 : -corridor - wall, door / 2, side > 0 ? corridor + wall : -corridor + 0.01,
         bim_map_server::kFree);
  }
  f.map = m;
  f.feature = {end, alcove_y0, end + alcove_depth, alcove_y1};
  f.mirror = {-end - alcove_depth, -alcove_y1, -end, -alcove_y0};
  return f;
}

MirrorRun mirrorRun(const MirrorFloor& floor, uint64_t seed, const SimulationOptions& base) {
  std::mt19937_64 rng(seed);
  MirrorRun out;
  out.plus_wing = seed % 2 == 1;
  const double x0 = std::uniform_real_distribution<double>(3.5, 5.0)(rng);
  const double y = std::uniform_real_distribution<double>(-0.4, 0.4)(rng) * floor.corridor_half_width;
  const double x1 = floor.wing_end - 1.2;
  std::vector<Pose2D> path;
  for (double x = x0; x <= x1 + 1e-9; x += 0.1)
    path.push_back(out.plus_wing ? Pose2D{x, y, 0.0} : Pose2D{-x, -y, M_PI});
  SimulationOptions o = base;
  o.seed = seed;
  o.odometry.seed = seed;
  o.start_index = 0;
  o.kidnap_time = -1.0;
  o.duration = (x1 - x0) / o.speed;
  out.run = simulate(floor.map, path, o);
  out.seen.assign(out.run.steps.size(), false);
  const auto& spec = out.run.laser;
  for (size_t k = 0; k < out.run.steps.size(); ++k) {
    const Step& s = out.run.steps[k];
    const Pose2D laser = compose(s.truth, out.run.laser_mount);
    for (size_t b = 0; b < s.ranges.size() && !out.seen[k]; ++b) {
      const double r = s.ranges[b];
      if (!std::isfinite(r)) continue;
      const double a = laser.yaw + spec.angle(static_cast<int>(b));
      const double ex = laser.x + r * std::cos(a), ey = laser.y + r * std::sin(a);
      out.seen[k] = out.plus_wing ? ex > floor.wing_end + 0.05 && floor.feature.contains(ex, ey, 0.05)
                                  : std::abs(ex + floor.wing_end) < 0.1 && floor.mirror.contains(ex, ey);
    }
  }
  return out;
}

}  // namespace gmcl_handoff::sim
