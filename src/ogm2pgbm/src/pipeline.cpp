#include "ogm2pgbm/pipeline.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <unordered_map>
#include <stdexcept>

#include "ogm2pgbm/motion.h"
#include "ogm2pgbm/parallel.h"

namespace ogm2pgbm {

namespace {

using Clock = std::chrono::steady_clock;

// Planning grid: a coarse cell is free only when all its map cells are inside free space.
cv::Mat1b downsampleAll(const cv::Mat1b& fine, int f) {
  if (f <= 1) return fine.clone();
  const int w = fine.cols / f, h = fine.rows / f;
  cv::Mat1b out(h, w, uchar(0));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      bool all = true;
      for (int dy = 0; dy < f && all; ++dy) {
        const uchar* row = fine.ptr<uchar>(y * f + dy) + x * f;
        for (int dx = 0; dx < f; ++dx)
          if (!row[dx]) {
            all = false;
            break;
          }
      }
      out(y, x) = all ? 255 : 0;
    }
  return out;
}

std::vector<Eigen::Vector3f> voxelFilter(const std::vector<Eigen::Vector3f>& pts, double voxel) {
  if (voxel <= 0.0) return pts;
  std::map<std::pair<int64_t, int64_t>, size_t> seen;
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : pts) {
    const auto key = std::make_pair(static_cast<int64_t>(std::floor(p.x() / voxel)),
                                    static_cast<int64_t>(std::floor(p.y() / voxel)));
    if (seen.emplace(key, out.size()).second) out.push_back(p);
  }
  return out;
}

}  // namespace

RangeData toRangeData(const Pose2D& pose, const LaserSpec& spec, const std::vector<RayResult>& rays) {
  // A return lies exactly on the boundary of the wall cell it entered; taken a millimetre further it falls
  // inside that cell rather than, by rounding, into the free cell in front of it.
  constexpr double kIntoSurface = 1e-3;
  RangeData d;
  d.origin = {pose.x, pose.y};
  for (size_t i = 0; i < rays.size(); ++i) {
    const double a = pose.yaw + spec.angle(static_cast<int>(i));
    const Eigen::Vector2d dir(std::cos(a), std::sin(a));
    if (rays[i].hit()) {
      if (rays[i].range >= spec.range_min) d.returns.push_back(d.origin + (rays[i].range + kIntoSurface) * dir);
      continue;
    }
    if (rays[i].range > 0.0) d.misses.push_back(d.origin + rays[i].range * dir);
  }
  return d;
}

Ogm2PgbmResult Ogm2PgbmPipeline::run(const bim_map_server::OccupancyMap& map) const {
  Ogm2PgbmResult r;
  auto t0 = Clock::now();
  auto stage = [&](const std::string& name) {
    const auto now = Clock::now();
    r.stage_seconds.emplace_back(name, std::chrono::duration<double>(now - t0).count());
    t0 = now;
  };
  auto report = [&](const std::string& s, double f) {
    if (progress_) progress_(s, f);
  };
  if (map.empty()) throw std::runtime_error("the map is empty");

  // 1. Free space inside the building.
  report("free space", 0.0);
  r.free_space = FreeSpaceMask(options_.free_space).compute(map);
  if (r.free_space.inside_cells == 0)
    throw std::runtime_error(r.free_space.free_cells == 0
                                 ? "the map has no free space (no cell below the free threshold)"
                                 : "the map has no free space inside a building (all free space is connected "
                                   "to the map border, even with openings up to " +
                                       std::to_string(options_.free_space.max_gap) + " m closed)");
  stage("free space");

  // 2. Skeleton and its dilation on the planning grid.
  report("skeleton", 0.0);
  r.planning_factor = std::max(1, static_cast<int>(std::lround(options_.planning_resolution / map.resolution)));
  r.planning_free = downsampleAll(r.free_space.inside, r.planning_factor);
  if (cv::countNonZero(r.planning_free) == 0) {
    r.planning_factor = 1;  // spaces narrower than a planning cell: plan on the map itself
    r.planning_free = r.free_space.inside.clone();
  }
  r.skeleton = Skeletonizer().thin(r.planning_free);
  r.coverage_region = dilateWithin(r.skeleton, r.planning_free, options_.skeleton_dilation);
  stage("skeleton");

  // 3. Coverage paths, one per connected part, then poses every `spacing` m.
  report("coverage", 0.0);
  const auto paths = CoveragePlanner().plan(r.coverage_region);
  const double cell = map.resolution * r.planning_factor;
  const double c = std::cos(map.origin_yaw), s = std::sin(map.origin_yaw);
  auto toWorld = [&](double gx, double gy) {  // planning-grid coordinates -> world
    const double lx = gx * cell, ly = gy * cell;
    return Eigen::Vector2d(map.origin_x + c * lx - s * ly, map.origin_y + s * lx + c * ly);
  };
  auto insideFree = [&](double wx, double wy) {
    int x, y;
    return map.worldToCell(wx, wy, &x, &y) && r.free_space.inside(y, x);
  };
  stage("coverage");
  report("waypoints", 0.0);
  for (const auto& path : paths) {
    std::vector<Eigen::Vector2d> poly;
    poly.reserve(path.size());
    for (const auto& p : path) poly.push_back(toWorld(p.x + 0.5, p.y + 0.5));
    std::vector<Pose2D> poses = decimateByDistance(poly, options_.waypoints, insideFree);
    if (poses.empty()) continue;
    r.segment_starts.push_back(r.poses.size());
    for (size_t i = 1; i < poses.size(); ++i) r.path_length += std::hypot(poses[i].x - poses[i - 1].x, poses[i].y - poses[i - 1].y);
    r.poses.insert(r.poses.end(), poses.begin(), poses.end());
  }
  if (r.poses.empty()) throw std::runtime_error("the coverage planner found no path through the free space");
  r.times = timesAlongPath(r.poses, options_.speed, options_.angular_speed, options_.start_time);
  stage("waypoints");

  // Nodes: every pose, or (full-circle sensor) the poses farther than 0.9 spacing from every earlier node.
  const bool full_circle = options_.sensor.num_beams * options_.sensor.angle_increment >= 2.0 * M_PI - 1e-6;
  std::vector<size_t> node_segment_starts;
  {
    const double cell = 0.9 * options_.waypoints.spacing;
    std::unordered_map<int64_t, std::vector<size_t>> grid;  // hash cell -> node positions
    auto key = [](int64_t gx, int64_t gy) {  // shifted unsigned: a negative cell index shifted is UB before C++20
      return static_cast<int64_t>((static_cast<uint64_t>(gx) << 32) ^ (static_cast<uint64_t>(gy) & 0xffffffffu));
    };
    size_t seg = 0;
    for (size_t i = 0; i < r.poses.size(); ++i) {
      const bool segment_start = seg < r.segment_starts.size() && r.segment_starts[seg] == i;
      bool redundant = false;
      const int64_t gx = static_cast<int64_t>(std::floor(r.poses[i].x / cell));
      const int64_t gy = static_cast<int64_t>(std::floor(r.poses[i].y / cell));
      if (full_circle && options_.skip_redundant_scans && !segment_start) {
        for (int64_t ox = -1; ox <= 1 && !redundant; ++ox)
          for (int64_t oy = -1; oy <= 1 && !redundant; ++oy) {
            auto it = grid.find(key(gx + ox, gy + oy));
            if (it == grid.end()) continue;
            for (size_t j : it->second)
              if (std::hypot(r.poses[j].x - r.poses[i].x, r.poses[j].y - r.poses[i].y) < cell) {
                redundant = true;
                break;
              }
          }
      }
      if (segment_start) {
        node_segment_starts.push_back(r.node_poses.size());
        ++seg;
      }
      if (redundant) continue;
      grid[key(gx, gy)].push_back(i);
      r.node_poses.push_back(i);
    }
  }

  // 4. Ray-cast scans at every node.
  const RayCaster caster(map, options_.free_space.free_max, options_.free_space.occupied_min);
  const size_t n = r.node_poses.size();
  r.scans.resize(n);
  std::atomic<size_t> done{0};
  parallelFor(n, options_.threads, [&](size_t k) {
    const Pose2D& p = r.poses[r.node_poses[k]];
    r.scans[k] = caster.scan(p.x, p.y, p.yaw, options_.sensor);
    const size_t d = ++done;
    if (progress_ && d % 500 == 0) report("ray casting", static_cast<double>(d) / n);
  });
  stage("ray casting");

  // 5. Submaps, nodes and constraints.
  report("submaps", 0.0);
  SubmapBuildInput in;
  for (size_t k = 0; k < n; ++k) in.poses.push_back(r.poses[r.node_poses[k]]);
  in.segment_starts = node_segment_starts;
  in.scans.resize(n);
  in.node_points.resize(n);
  in.timestamps.resize(n);
  parallelFor(n, options_.threads, [&](size_t i) {
    in.scans[i] = toRangeData(in.poses[i], options_.sensor, r.scans[i]);
    std::vector<Eigen::Vector3f> pts;
    for (size_t b = 0; b < r.scans[i].size(); ++b)
      if (r.scans[i][b].hit() && r.scans[i][b].range >= options_.sensor.range_min) {
        const double a = options_.sensor.angle(static_cast<int>(b));
        pts.emplace_back(static_cast<float>(r.scans[i][b].range * std::cos(a)),
                         static_cast<float>(r.scans[i][b].range * std::sin(a)), 0.0f);
      }
    in.node_points[i] = voxelFilter(pts, options_.node_voxel_size);
    in.timestamps[i] = options_.node_timestamps == NodeTimestamps::kUnixEpoch
                           ? kUtsEpochOffsetTicks + static_cast<int64_t>(i)
                           : toUniversalTicks(r.times[r.node_poses[i]]);
  });
  SubmapOptions submap_options = options_.submaps;
  if (submap_options.resolution <= 0.0) submap_options.resolution = std::max(map.resolution, options_.min_auto_resolution);
  // Submap cells on the map's own lattice (exact when the resolutions agree and the map is not rotated).
  submap_options.lattice_origin = {map.origin_x, map.origin_y};
  LatticeReference reference;
  if (submap_options.grid_model == GridModel::kKnown) {
    reference = LatticeReference::fromMap(map, submap_options.resolution, submap_options.lattice_origin,
                                          options_.free_space.free_max, options_.free_space.occupied_min);
    in.reference = &reference;
  }
  r.map = SubmapBuilder(submap_options, options_.threads).build(in);
  // What a Cartographer run of the virtual robot records: its 2D options with this run's values.
  TrajectoryBuilderRecord record;
  record.sensors = {{TrajectoryBuilderRecord::SensorId::Type::kRange, "scan"},
                    {TrajectoryBuilderRecord::SensorId::Type::kOdometry, "odom"}};
  record.min_range = static_cast<float>(options_.sensor.range_min);
  record.max_range = static_cast<float>(options_.sensor.range_max);
  record.motion_filter_max_distance_meters = options_.waypoints.spacing;
  record.num_range_data = submap_options.num_range_data;
  record.resolution = static_cast<float>(submap_options.resolution);
  record.hit_probability = submap_options.hit_probability;
  record.miss_probability = submap_options.miss_probability;
  r.map.builder_options = {record};
  stage("submaps");
  report("done", 1.0);
  return r;
}

}  // namespace ogm2pgbm
