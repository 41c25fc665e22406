// OGM -> pose-graph map: the paper's step 2, composed from the stages of this library.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/coverage_planner.h"
#include "ogm2pgbm/free_space_mask.h"
#include "ogm2pgbm/pose_graph_map.h"
#include "ogm2pgbm/ray_caster.h"
#include "ogm2pgbm/skeleton.h"
#include "ogm2pgbm/submap_builder.h"
#include "ogm2pgbm/waypoints.h"

namespace ogm2pgbm {

// The stamps of the pose-graph map's nodes (Cartographer's node times; submaps have none of their own).
enum class NodeTimestamps {
  // Node k at the Unix epoch + k x 100 ns (Cartographer's tick): every live ROS time, wall clock or simulated,
  // is later than the whole frozen trajectory, so Cartographer takes a live node's own time when it asks whether
  // a localization trajectory's link to the map is recent (global_constraint_search_after_n_seconds), and a
  // start_trajectory initial pose (stamped ros::Time(0), the epoch) refers to node 0 exactly.
  kUnixEpoch,
  // The virtual robot's times along its path from `start_time` (the --bag's stamps). A live run whose clock is
  // earlier than these (a simulation starting at 0 s) looks stale against the map in Cartographer.
  kAlongPath,
};

struct Ogm2PgbmOptions {
  FreeSpaceOptions free_space;
  double planning_resolution = 0.1;  // m; grid of the skeleton and the coverage planner (>= the map's)
  // Cells of the planning grid added around the skeleton before coverage (the paper dilates it). 0 follows
  // the skeleton itself: the smoothest path, and it already reaches every room (the skeleton is 8-connected).
  int skeleton_dilation = 0;
  // Spacing of the virtual robot's scans along the path: 0.2 m, Cartographer's motion filter distance
  // (motion_filter.max_distance_meters), so nodes lie as a Cartographer run of this drive would insert them.
  WaypointOptions waypoints = [] {
    WaypointOptions w;
    w.spacing = 0.2;
    return w;
  }();
  // With a full-circle sensor a scan from where one was already taken adds nothing (backtracking out of a
  // dead end, turning on the spot): such poses stay on the trajectory but get no node.
  bool skip_redundant_scans = true;
  // The virtual LiDAR that builds the map: a full circle sees every wall from the skeleton.
  LaserSpec sensor = LaserSpec::fromFieldOfView(720, 2.0 * 3.14159265358979323846, 0.06, 15.0);
  // Submap resolution <= 0 (the default): the map's own, but at least min_auto_resolution, so a pbstream
  // reproduces its OGM cell for cell and 0.01 m maps do not produce gigabyte submaps.
  SubmapOptions submaps = [] {
    SubmapOptions s;
    s.resolution = 0.0;
    return s;
  }();
  double min_auto_resolution = 0.025;
  double node_voxel_size = 0.05;     // m; voxel filter of the node point clouds stored in the pbstream
  double speed = 0.5;                // m/s and rad/s of the virtual robot (timestamps, bag)
  double angular_speed = 1.0;
  double start_time = 1.7e9;         // Unix s of the first scan (bag stamps; node stamps with kAlongPath)
  NodeTimestamps node_timestamps = NodeTimestamps::kUnixEpoch;
  int threads = 0;                   // ray casting and submap threads; 0 = all cores
};

// What the pipeline made, beyond the map: for previews, bags and tests.
struct Ogm2PgbmResult {
  PoseGraphMap map;
  FreeSpace free_space;
  int planning_factor = 1;   // planning cell = factor x factor map cells
  cv::Mat1b planning_free;   // planning grid (row = grid y)
  cv::Mat1b skeleton;
  cv::Mat1b coverage_region; // the dilated skeleton
  std::vector<Pose2D> poses;          // the virtual robot's trajectory, in order
  std::vector<size_t> segment_starts; // first pose of each free-space part
  std::vector<double> times;          // Unix s per pose
  std::vector<size_t> node_poses;     // indices into `poses` of the scans that became nodes
  std::vector<std::vector<RayResult>> scans;  // per node, beam order of `sensor`
  double path_length = 0.0;           // m travelled by the virtual robot (jumps excluded)
  std::vector<std::pair<std::string, double>> stage_seconds;
};

// Progress reports: stage name and fraction done (0..1) of that stage.
using ProgressCallback = std::function<void(const std::string& stage, double fraction)>;

class Ogm2PgbmPipeline {
 public:
  explicit Ogm2PgbmPipeline(const Ogm2PgbmOptions& options, ProgressCallback progress = nullptr)
      : options_(options), progress_(std::move(progress)) {}
  // Throws std::runtime_error when the map has no usable free space.
  Ogm2PgbmResult run(const bim_map_server::OccupancyMap& map) const;

  const Ogm2PgbmOptions& options() const { return options_; }

 private:
  Ogm2PgbmOptions options_;
  ProgressCallback progress_;
};

// The map-frame end points of one simulated scan, split into returns and free-space ends.
RangeData toRangeData(const Pose2D& pose, const LaserSpec& spec, const std::vector<RayResult>& rays);

}  // namespace ogm2pgbm
