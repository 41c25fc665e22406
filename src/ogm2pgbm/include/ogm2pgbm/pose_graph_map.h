// The pose-graph map as Cartographer stores it (submaps, trajectory nodes, constraints), free of ROS and
// protobuf types: what the pipeline produces, the pbstream writer serializes, the reader returns and the
// graph localizer matches against.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace ogm2pgbm {

// A rigid transform in 3D (Cartographer's Rigid3d). For 2D maps z = 0 and the rotation is about z.
struct Rigid3 {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();

  static Rigid3 from2D(double x, double y, double yaw);
  double yaw() const;  // rotation about z (the 2D heading)
  Rigid3 inverse() const;
  Rigid3 operator*(const Rigid3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
};

// Cartographer's grid encoding constants (ProbabilityGrid, value_conversion_tables).
constexpr float kMinCorrespondenceCost = 0.1f;  // 1 - p_max(0.9)
constexpr float kMaxCorrespondenceCost = 0.9f;  // 1 - p_min(0.1)
constexpr uint16_t kUnknownCell = 0;            // cell never observed
constexpr uint16_t kUpdateMarker = 1u << 15;    // must be clear in serialized cells

// Correspondence cost c in [0.1, 0.9] <-> stored value 1..32767 (0 = unknown).
uint16_t correspondenceCostToValue(float cost);
float valueToCorrespondenceCost(uint16_t value);  // 0 -> kMaxCorrespondenceCost (treated as unknown)

// A 2D probability grid in Cartographer's layout: cells are indexed from `max` (the corner with the
// largest x and y of the submap's local frame); x_idx grows towards -y, y_idx towards -x, and
// num_x_cells spans the local y axis. cells[num_x_cells * y_idx + x_idx] holds correspondence-cost values.
struct SubmapGrid {
  double resolution = 0.05;
  double max_x = 0.0;  // MapLimits.max in the submap's local frame [m]
  double max_y = 0.0;
  int num_x_cells = 0;
  int num_y_cells = 0;
  std::vector<uint16_t> cells;
  // Inclusive bounds of the observed cells (CellBox). Empty when max < min.
  int known_min_x = 0, known_min_y = 0, known_max_x = -1, known_max_y = -1;
  float min_correspondence_cost = kMinCorrespondenceCost;
  float max_correspondence_cost = kMaxCorrespondenceCost;

  bool empty() const { return num_x_cells <= 0 || num_y_cells <= 0; }
  uint16_t value(int x_idx, int y_idx) const { return cells[static_cast<size_t>(num_x_cells) * y_idx + x_idx]; }
  // Local coordinates of a cell centre, and the cell containing a local point (false if outside).
  Eigen::Vector2d cellCenter(int x_idx, int y_idx) const;
  bool cellIndex(const Eigen::Vector2d& local, int* x_idx, int* y_idx) const;
  // Occupancy probability of a cell (p = 1 - c); a negative value for unknown cells.
  double probability(int x_idx, int y_idx) const;
};

struct SubmapId {
  int trajectory_id = 0;
  int submap_index = 0;
  bool operator==(const SubmapId& o) const { return trajectory_id == o.trajectory_id && submap_index == o.submap_index; }
};

struct NodeId {
  int trajectory_id = 0;
  int node_index = 0;
  bool operator==(const NodeId& o) const { return trajectory_id == o.trajectory_id && node_index == o.node_index; }
};

// A submap: a probability grid in its local frame and its pose in the map (global) frame.
struct Submap {
  SubmapId id;
  Rigid3 local_pose;   // Submap2D.local_pose (the grid's frame in the trajectory's local frame)
  Rigid3 global_pose;  // PoseGraph.Trajectory.Submap.pose
  int num_range_data = 0;
  bool finished = true;
  SubmapGrid grid;
};

// A trajectory node: one scan with its pose.
struct TrajectoryNode {
  NodeId id;
  int64_t timestamp = 0;  // Cartographer ticks: 100 ns since 0001-01-01 (see toUniversalTicks)
  Rigid3 local_pose;      // TrajectoryNodeData.local_pose
  Rigid3 global_pose;     // PoseGraph.Trajectory.Node.pose
  Eigen::Quaterniond gravity_alignment = Eigen::Quaterniond::Identity();
  // filtered_gravity_aligned_point_cloud: scan end points in the gravity-aligned robot frame [m].
  std::vector<Eigen::Vector3f> points;
};

// A node -> submap constraint: relative_pose is the node's pose in the submap's frame.
struct Constraint {
  enum class Tag { kIntraSubmap = 0, kInterSubmap = 1 };
  SubmapId submap_id;
  NodeId node_id;
  Rigid3 relative_pose;
  Tag tag = Tag::kIntraSubmap;
  double translation_weight = 1.0;
  double rotation_weight = 1.0;
};

// How a trajectory's submaps and nodes were made, as Cartographer records it for each trajectory
// (TrajectoryBuilderOptionsWithSensorIds: the 2D local trajectory builder's options and the sensor ids). A frozen
// load only stores it; it tells a reader (and `pbstream_info`) what resolution, submap size, motion filter and
// insertion model stand behind the grids. The defaults are Cartographer's stock 2D configuration
// (trajectory_builder_2d.lua) without IMU; the writer fills every option of that configuration, these values
// where they are given.
struct TrajectoryBuilderRecord {
  struct SensorId {
    enum class Type { kRange = 0, kImu = 1, kOdometry = 2, kFixedFramePose = 3, kLandmark = 4, kLocalSlamResult = 5 };
    Type type = Type::kRange;
    std::string id;
  };
  std::vector<SensorId> sensors = {{SensorId::Type::kRange, "scan"}};
  bool has_2d_options = true;  // false: an empty options message (what ogm2pgbm wrote before), or a 3D trajectory
  float min_range = 0.0f, max_range = 30.0f;  // m
  float missing_data_ray_length = 5.0f;       // m
  int num_accumulated_range_data = 1;
  float voxel_filter_size = 0.025f;           // m
  double motion_filter_max_time_seconds = 5.0;
  double motion_filter_max_distance_meters = 0.2;
  double motion_filter_max_angle_radians = 0.017453292519943295;  // 1 deg
  int num_range_data = 90;                    // submaps.num_range_data
  float resolution = 0.05f;                   // submaps.grid_options_2d.resolution
  double hit_probability = 0.55, miss_probability = 0.49;  // the probability-grid inserter's
  bool insert_free_space = true;
  bool use_imu_data = false;
  bool collate_fixed_frame = true;            // TrajectoryBuilderOptions.collate_fixed_frame (stock: true)
};

// Everything a frozen map holds. Vectors are ordered by (trajectory_id, index).
struct PoseGraphMap {
  uint32_t format_version = 2;
  std::vector<Submap> submaps;
  std::vector<TrajectoryNode> nodes;
  std::vector<Constraint> constraints;
  int num_trajectories = 1;
  // Per trajectory id 0..num_trajectories-1 (missing entries: RANGE "scan" with an empty options message).
  std::vector<TrajectoryBuilderRecord> builder_options;
  // Records a frozen load skips, counted by the reader (odometry, imu, fixed-frame, landmark, trajectory data).
  size_t num_skipped_records = 0;
};

// Unix time [s] <-> Cartographer universal-time ticks (100 ns since 0001-01-01).
constexpr int64_t kUtsEpochOffsetTicks = 621355968000000000LL;
int64_t toUniversalTicks(double unix_seconds);
double fromUniversalTicks(int64_t ticks);

}  // namespace ogm2pgbm
