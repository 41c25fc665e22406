// Simulates a robot run through an as-built world: 2D LiDAR scans (with walking people), wheel odometry
// with drift and ground truth, on the sensors' own schedules. The scenario bench's sensor model; ROS-free
// (the simulate_run tool writes the result as a rosbag).
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "ogm2pgbm/mesh_world.h"
#include "ogm2pgbm/motion.h"
#include "ogm2pgbm/ray_caster.h"
#include "ogm2pgbm/waypoints.h"

namespace ogm2pgbm {

struct TimedPose {
  double t = 0.0;  // s
  Pose2D pose;
};

// A planned robot trajectory: poses in time, interpolated in between (position linearly, heading along the
// shorter arc). Sample it densely (the bench writes 100 Hz): the interpolation is what the robot drives.
class TimedTrajectory {
 public:
  // Throws std::invalid_argument when empty or when times do not strictly increase.
  explicit TimedTrajectory(std::vector<TimedPose> samples);
  Pose2D at(double t) const;  // clamped to the first / last sample
  double startTime() const { return samples_.front().t; }
  double endTime() const { return samples_.back().t; }
  const std::vector<TimedPose>& samples() const { return samples_; }

 private:
  std::vector<TimedPose> samples_;
};

// A walking person: a disc following its samples (t, x, y); absent before its first and after its last sample.
struct PersonTrack {
  int id = 0;
  double radius = 0.25;  // m
  std::vector<double> t, x, y;
};

// The people visible at time t.
std::vector<Disc> peopleAt(const std::vector<PersonTrack>& people, double t);

// Teleports the robot (the "kidnapped robot" problem): at `at` [s after the trajectory's start] the robot is
// moved to where the trajectory would be `skip` s later and drives on from there. Ground truth jumps;
// odometry does not see the jump (the wheels did not turn).
struct Kidnap {
  double at = -1.0;   // s; < 0 = no kidnapping
  double skip = 0.0;  // s of trajectory jumped over, > 0
  bool enabled() const { return at >= 0.0; }
};

// The Hokuyo UST-10LX: 270 deg field of view, 1081 beams (0.25 deg), 0.06-10 m (its rated range; the
// ideal laser of the raster bench).
LaserSpec hokuyoUst10lx();

// How a beam reads when nothing returned it.
enum class NoReturn {
  kInfinity,       // +Inf (REP 117)
  kNaN,            // NaN (urg_node for a zero reading)
  kBelowRangeMin,  // an error code below range_min (urg_node passes the sensor's codes through as ranges)
};

// How the simulated LiDAR differs from an ideal range finder. Default-constructed: ideal (exact ranges apart
// from `range_noise`, every surface returns, instantaneous scans, no return = +Inf). `hokuyoUst10lxRun()`
// sets what a Hokuyo UST-10LX behind urg_node does.
struct LidarEffects {
  // Mixed pixels: where neighbouring beams differ by more than `mixed_pixel_min_gap` m (a depth edge), one of
  // the two returns a range between the two surfaces with this probability (per edge).
  double mixed_pixel_probability = 0.0;
  double mixed_pixel_min_gap = 0.1;  // m
  // Glass (3D worlds): a pane returns the beam with probability oblique + (normal - oblique) * cos^lobe of
  // the incidence angle (specular back-reflection near head-on); otherwise the beam passes through it.
  double glass_return_normal = 1.0, glass_return_oblique = 1.0, glass_lobe_exponent = 8.0;
  // Grazing incidence (3D worlds): beyond this angle from the surface normal the dropout probability rises
  // linearly to 1 at 90 deg; >= 90 = never.
  double grazing_dropout_start_deg = 90.0;
  // Every return up to `rated_range`; beyond it the detection probability falls linearly to 0 at
  // `detection_range` (dark or far surfaces). Both <= 0: no falloff (LaserSpec::range_max limits).
  double rated_range = 0.0, detection_range = 0.0;  // m
  NoReturn no_return = NoReturn::kInfinity;
  double error_code_range = 0.001;  // m: what a beam without return reads with kBelowRangeMin
  // The scanner's mirror sweeps the beams one after another (a full turn per scan period): beam i is
  // measured at stamp + i * time_increment while the robot moves on. false: all beams at the stamp.
  bool sweep = false;
};

struct RunSimulatorConfig {
  LaserSpec laser = hokuyoUst10lx();
  double scan_rate = 40.0;   // Hz (UST-10LX: 25 ms per scan)
  double scan_phase = 0.005; // s; first scan after the first odometry tick: the sensors run on their own clocks
  double odom_rate = 50.0;   // Hz
  // Gaussian range noise [m]. The UST-10LX datasheet gives +-40 mm accuracy; read as about 2 sigma.
  double range_noise = 0.02;
  // Laser mounting on base_link [m, m, rad]: ahead of the base, so a localizer that mixes up frames shows it.
  double laser_x = 0.2, laser_y = 0.0, laser_yaw = 0.0;
  // Odometry drift: Thrun's odometry motion model (motion.h) applied to motion increments of
  // `noise_step_distance` m or `noise_step_angle` rad, whichever comes first (AMCL's update_min_d is 0.2 m),
  // so the alphas mean the same whatever the odometry rate; ticks in between share their increment's error
  // in proportion to the progress made. Defaults give about 2 % of distance along track, 3 deg heading std per
  // 10 m straight and 3 % of the angle turned (see bench/README.md).
  OdometryNoise odometry{0.03, 0.0006, 0.02, 0.002, 1};
  double noise_step_distance = 0.2;  // m
  double noise_step_angle = 0.2;     // rad
  LidarEffects lidar;       // the sensor model's imperfections (default: none)
  // 3D worlds: the laser's height above base_link and the floor's z in the map frame (beams are cast in the
  // horizontal plane at floor_z + laser_z).
  double laser_z = 0.3, floor_z = 0.0;
  bool noise_free = false;  // exact ranges and odometry, no sensor effects (tests; the bag carries the same stamps)
  uint64_t seed = 1;        // range noise and odometry drift; the same seed gives the same run
  Kidnap kidnap;
  int threads = 1;  // ray-casting threads (results do not depend on it)
};

// The defaults of a Hokuyo UST-10LX read through urg_node: 0.02-30 m in the messages (what the driver reports),
// every return within its rated 10 m and fewer up to 25 m, mixed pixels at depth edges, glass mostly
// transparent, dropouts at grazing incidence, no return as an error code below range_min, and the mirror's
// sweep over 270 of 360 deg in 25 ms (time_increment 17.4 us).
RunSimulatorConfig hokuyoUst10lxRun();

// Seconds between two beams of a sweeping scanner (a full turn per scan period), 0 when not sweeping.
double beamTimeIncrement(const RunSimulatorConfig& config);

struct Twist2D {
  double v = 0.0;  // m/s forward
  double w = 0.0;  // rad/s
};

// A simulated run. Times are on the trajectory's clock [s]; each stream is in time order.
struct SimulatedRun {
  std::vector<double> scan_times;
  std::vector<std::vector<float>> scans;  // LaserScan ranges, no return as config.lidar.no_return says
  std::vector<double> odom_times;
  std::vector<Pose2D> odom;    // odom -> base_link, starting at (0, 0, 0) where the robot starts
  std::vector<Twist2D> twist;  // in base_link, from consecutive odometry poses
  std::vector<double> truth_times;  // every odometry tick and every scan stamp
  std::vector<Pose2D> truth;        // map -> base_link
  double path_length = 0.0;         // m driven (the kidnap jump not counted)
};

// Simulates the sensors along a trajectory in an as-built world: a raster (2D occupancy grid) or a mesh (3D).
class RunSimulator {
 public:
  // `world` must outlive the simulator.
  RunSimulator(const bim_map_server::OccupancyMap& world, const RunSimulatorConfig& config);
  // A 3D world; `drivable` (optional, must outlive the simulator) is checked for the robot's poses as the
  // raster world is.
  RunSimulator(const MeshWorld& world, const RunSimulatorConfig& config,
               const bim_map_server::OccupancyMap* drivable = nullptr);

  // Throws std::invalid_argument for a bad configuration, and when the robot would stand in a cell that is
  // not free in the world (the route was not drivable), naming the time.
  SimulatedRun simulate(const TimedTrajectory& trajectory, const std::vector<PersonTrack>& people = {}) const;

  // Where the robot truly is at trajectory time t, the kidnapping applied.
  Pose2D truthAt(const TimedTrajectory& trajectory, double t) const;
  // The laser's pose in the map for a base pose.
  Pose2D laserPose(const Pose2D& base) const;
  // Noise-free ranges of one scan from a base pose, all beams at once (what the tests compare against).
  std::vector<float> castScan(const Pose2D& base, const std::vector<Disc>& people) const;

 private:
  struct Echo {
    bool hit = false;
    double range = 0.0;
  };
  // One beam from the laser pose `l` at `angle` (map frame), with the sensor effects drawn from `rng` (none
  // when it is null).
  Echo traceBeam(const Pose2D& l, double angle, const std::vector<Disc>& discs, std::mt19937_64* rng) const;
  std::vector<float> simulateScan(const TimedTrajectory& trajectory, double t, const std::vector<PersonTrack>& people,
                                  uint64_t scan_seed) const;
  float noReturn() const;

  const bim_map_server::OccupancyMap* grid_ = nullptr;  // raster world, or the mesh world's drivable map
  const MeshWorld* mesh_ = nullptr;
  RunSimulatorConfig config_;
  std::unique_ptr<RayCaster> caster_;  // over grid_
};

// Wheel odometry for true base poses along a continuous motion: `simulateOdometry` on increments of
// `step_distance` m / `step_angle` rad, interpolated in between (see RunSimulatorConfig::odometry).
std::vector<Pose2D> simulateWheelOdometry(const std::vector<Pose2D>& motion, const OdometryNoise& noise,
                                          double step_distance, double step_angle);

}  // namespace ogm2pgbm
